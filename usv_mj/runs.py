"""Run folders: every long job writes its config, seeds, versions and outputs into one folder.

A resumable job (``simulate``, ``evaluate``, ``scenarios generate``, and any later long command) keeps its folder
in a state that an interrupt cannot corrupt:

* :meth:`Run.start` refuses a folder that is not empty (unless ``overwrite``: then a folder of an earlier run is
  cleared) and writes ``run.json``: the job, its arguments and ``"status": "running"``; the status becomes
  ``"complete"`` only when every output is written, ``"interrupted"`` on SIGINT or SIGTERM.
* Each finished unit of work (an episode, a scenario) is appended as one JSON line (:meth:`Run.append`) the moment it
  ends, together with its files; writes happen inside :func:`protected`, so an interrupt never tears them.
* :func:`guard` runs the job with SIGINT and SIGTERM turned into :class:`Interrupted` (deferred while a write is
  in progress): the job stops, ``run.json`` says ``"interrupted"``, and one line on stderr says what was kept and
  how to go on; the exit status is 128 + the signal number (130, 143), as for a shell.
* :meth:`Run.load` reopens such a folder with its saved arguments (``--resume``); :meth:`Run.rows` gives the units
  it kept, so the job runs only the rest. A job whose units are seeded by their index (episode k, scenario k) thus gives the
  same final result as an uninterrupted run.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

STATE_FILE = "run.json"
"""The state file of a resumable run folder."""
SCRATCH = "partial"
"""The folder of files a resumed run needs but a finished one does not (removed when the run completes)."""
MARKERS = (STATE_FILE, "config.json", "manifest.json")
"""Files that mark a folder as one a usv-mj command wrote (only such a folder is cleared by ``overwrite``)."""


def versions() -> dict:
    """Versions of the toolkit, Python and the pinned dependencies, and the git commit if any."""
    import mujoco

    info = {"usv_mj": _package_version(), "python": platform.python_version(), "numpy": np.__version__,
            "mujoco": mujoco.__version__, "platform": platform.platform()}
    try:
        root = Path(__file__).resolve().parent.parent
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, timeout=5)
        if commit.returncode == 0:
            info["git_commit"] = commit.stdout.strip()
            info["git_dirty"] = bool(dirty.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def _package_version() -> str:
    from usv_mj import __version__

    return __version__


def create_run_dir(out: str | Path | None, job: str, create: bool = True) -> Path:
    """The folder ``out``, or ``runs/<job>-<UTC timestamp>`` when ``out`` is None; made if ``create``."""
    if out is None:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%d-%H%M%S")
        out = Path("runs") / f"{job}-{stamp}"
    path = Path(out)
    if create:
        path.mkdir(parents=True, exist_ok=True)
    return path


def write_json(path: str | Path, payload) -> None:
    """Write JSON with NaN/inf as null and numpy scalars as numbers, atomically (a temporary file, then a rename)."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.tmp")
    with protected():
        temporary.write_text(json.dumps(to_jsonable(payload), indent=2) + "\n")
        os.replace(temporary, path)


def to_jsonable(value):
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


# ------------------------------------------------------------------------------------------------------------------
# Interrupts.
class Interrupted(Exception):
    """SIGINT or SIGTERM arrived while :func:`interrupts` was active."""

    def __init__(self, signum: int):
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(f"interrupted by {self.name}")

    @property
    def exit_code(self) -> int:
        """128 + the signal number, the shell's status of a process ended by that signal."""
        return 128 + self.signum


_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_protect = {"depth": 0, "pending": None}


def _handler(signum, frame) -> None:
    if _protect["depth"]:
        _protect["pending"] = signum
    else:
        raise Interrupted(signum)


@contextlib.contextmanager
def interrupts() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread (not KeyboardInterrupt
    or sudden death); inside :func:`protected` they wait until the protected section ends. Handlers are restored
    on exit."""
    previous = {s: signal.signal(s, _handler) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@contextlib.contextmanager
def protected() -> Iterator[None]:
    """A section that an interrupt must not cut (a file write and its bookkeeping): it is delivered at the end."""
    _protect["depth"] += 1
    try:
        yield
    finally:
        _protect["depth"] -= 1
        if not _protect["depth"] and _protect["pending"] is not None:
            signum, _protect["pending"] = _protect["pending"], None
            raise Interrupted(signum)


def ignore_interrupts() -> None:
    """For worker processes: SIGINT is the parent's to handle (a terminal sends it to the whole group), SIGTERM
    ends the worker (the parent terminates its pool when it stops)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


# ------------------------------------------------------------------------------------------------------------------
# Resumable run folders.
class Run:
    """A run folder with its state file ``run.json`` and its per-unit JSON-lines logs."""

    def __init__(self, path: Path, state: dict):
        self.path, self.state = Path(path), state
        self._session = time.perf_counter()

    @property
    def job(self) -> str:
        return self.state["job"]

    @property
    def arguments(self) -> dict:
        """The run-defining arguments the run was started with."""
        return self.state["arguments"]

    @classmethod
    def start(cls, out: str | Path | None, job: str, arguments: dict, overwrite: bool = False) -> Run:
        """Create the run folder ``out`` (default ``runs/<job>-<UTC time>``), marked running.

        An existing folder must be empty; with ``overwrite`` a folder that an earlier usv-mj run wrote (one with
        a file of :data:`MARKERS`) is cleared first. Anything else is refused with a ``ValueError``.
        """
        path = create_run_dir(out, job.split()[0], create=False)
        if path.exists():
            if not path.is_dir():
                raise ValueError(f"run folder {str(path)!r} is a file")
            if any(path.iterdir()):
                if not overwrite:
                    raise ValueError(f"run folder {str(path)!r} is not empty; give --overwrite to replace its run, "
                                     f"--resume {path} to continue it, or another --out")
                if not any((path / marker).exists() for marker in MARKERS):
                    raise ValueError(f"--overwrite: {str(path)!r} does not hold a usv-mj run ({', '.join(MARKERS)}); "
                                     f"refusing to clear it")
                for child in path.iterdir():
                    shutil.rmtree(child) if child.is_dir() and not child.is_symlink() else child.unlink()
        path.mkdir(parents=True, exist_ok=True)
        run = cls(path, {"job": job, "status": "running", "arguments": to_jsonable(arguments),
                         "started": _now(), "versions": versions()})
        run.save()
        return run

    @classmethod
    def load(cls, path: str | Path, job: str) -> Run:
        """The run folder ``path`` of ``job``, to continue it (read only: :meth:`mark_running` takes it over)."""
        path = Path(path)
        state_file = path / STATE_FILE
        if not state_file.is_file():
            raise ValueError(f"--resume {path}: no {STATE_FILE} there, so it is not a resumable usv-mj run folder")
        try:
            state = json.loads(state_file.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"--resume {path}: {STATE_FILE} is not valid JSON ({error})") from None
        if state.get("job") != job:
            raise ValueError(f"--resume {path}: that folder holds a {state.get('job')!r} run, not {job!r}")
        if state.get("status") == "complete":
            raise ValueError(f"--resume {path}: that run is complete; nothing to resume")
        return cls(path, state)

    def mark_running(self) -> None:
        """Take a loaded folder over for this process: status running again, one more resumption."""
        self._session = time.perf_counter()
        self.update(status="running", resumed=self.state.get("resumed", 0) + 1)

    def elapsed(self) -> float:
        """Seconds of work on this run, over every session (saved in the state at each interrupt)."""
        return self.state.get("seconds", 0.0) + time.perf_counter() - self._session

    def save(self) -> None:
        write_json(self.path / STATE_FILE, self.state)

    def update(self, **fields) -> None:
        """Set fields of the state and write it."""
        self.state.update(to_jsonable(fields))
        self.save()

    def complete(self, **fields) -> None:
        """Mark the run done (every output written); removes the scratch folder."""
        shutil.rmtree(self.path / SCRATCH, ignore_errors=True)
        self.update(status="complete", finished=_now(), seconds=self.elapsed(), **fields)

    @property
    def scratch(self) -> Path:
        """:data:`SCRATCH` (made on first use): files a resumed run needs, removed by :meth:`complete`."""
        folder = self.path / SCRATCH
        folder.mkdir(exist_ok=True)
        return folder

    def append(self, name: str, row: dict, files: Callable[[], None] | None = None) -> None:
        """Append ``row`` as one JSON line to ``name`` (flushed to disk), after writing its ``files()``."""
        with protected():
            if files is not None:
                files()
            (self.path / name).parent.mkdir(parents=True, exist_ok=True)
            with (self.path / name).open("a") as handle:
                handle.write(json.dumps(to_jsonable(row)) + "\n")
                handle.flush()
                os.fsync(handle.fileno())

    def rows(self, name: str) -> list[dict]:
        """The rows kept in ``name``: every complete JSON line (a line torn by a hard kill is dropped, and the file
        is rewritten without it)."""
        path = self.path / name
        if not path.exists():
            return []
        rows, torn = [], False
        for line in path.read_text().splitlines():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                torn = True
        if torn:
            self.rewrite(name, rows)
        return rows

    def rewrite(self, name: str, rows: list[dict]) -> None:
        """Replace ``name`` by ``rows`` (atomically)."""
        temporary = self.path / f".{name}.tmp"
        with protected():
            temporary.write_text("".join(json.dumps(to_jsonable(r)) + "\n" for r in rows))
            os.replace(temporary, self.path / name)


def check_resume(saved: dict, given: dict, defaults: dict) -> dict:
    """The arguments of a resumed run: the saved ones, where ``given`` (None: not on the command line) agrees.

    Raises ``ValueError`` naming the first argument given with another value than the run was started with.
    """
    merged = dict(saved)
    for name, value in given.items():
        if value is None:
            continue
        if name in saved and to_jsonable(value) != saved[name]:
            flag = "--" + name.replace("_", "-")
            raise ValueError(f"--resume: {flag} {value} differs from the run's {flag} {saved[name]} (a resumed run "
                             f"keeps its arguments; leave {flag} out)")
    for name, value in defaults.items():
        merged.setdefault(name, value)
    return merged


def command_arguments(args, command: str, defaults: dict, what: str = "run") -> tuple[Run | None, dict]:
    """The arguments of a run folder command and, with ``--resume DIR``, the run it continues.

    ``args`` is the parsed namespace (``resume``, ``overwrite``, ``out`` and one attribute per name of
    ``defaults``, None where not given). Without ``--resume``: the given arguments over ``defaults``, and no run
    (the command makes its folder once everything is checked). With it: the run in ``DIR`` and its saved arguments
    (:func:`check_resume`); ``--overwrite`` or an ``--out`` naming another folder is refused.
    """
    given = {name: getattr(args, name) for name in defaults}
    if args.resume is None:
        return None, {name: default if given[name] is None else given[name] for name, default in defaults.items()}
    if args.overwrite:
        raise ValueError(f"--resume continues a {what} and --overwrite replaces one: give only one of them")
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise ValueError(f"--out {args.out} and --resume {args.resume} name different folders")
    run = Run.load(args.resume, command)
    return run, check_resume(run.arguments, given, defaults)


def guard(run_of: Callable[[], Run | None], work: Callable[[], int], kept: Callable[[], str],
          command: str, on_interrupt: Callable[[], None] | None = None) -> int:
    """Run ``work()`` under :func:`interrupts`; on SIGINT/SIGTERM mark the run interrupted and say what was kept.

    ``run_of()`` is the run (None before its folder exists); ``kept()`` says what it kept ("7 of 20 episodes");
    ``on_interrupt()`` writes what the job wants on disk before it stops (e.g. a partial manifest).
    Returns ``work``'s exit status, or 128 + the signal number.
    """
    with interrupts():
        try:
            return work()
        except Interrupted as stop:
            for s in _SIGNALS:  # a second Ctrl-C must not cut the bookkeeping
                signal.signal(s, signal.SIG_IGN)
            run = run_of()
            if run is None:
                print(f"usv-mj {command}: {stop} before the run folder was made; nothing kept", file=sys.stderr)
            else:
                if on_interrupt is not None:
                    on_interrupt()
                run.update(status="interrupted", interrupted=_now(), signal=stop.name, seconds=run.elapsed())
                print(f"usv-mj {command}: {stop}: kept {kept()} in {run.path}; continue with "
                      f"usv-mj {command} --resume {run.path}", file=sys.stderr)
            return stop.exit_code


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
