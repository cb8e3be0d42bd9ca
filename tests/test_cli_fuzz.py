"""Fuzz of every sub-command's arguments: a bad number, name or path gets exit status 2, exactly one line on
stderr, nothing on stdout, and nothing written — before any work.

Two layers:

* generated: the ``usv-mj`` parser is walked (every sub-command of :data:`usv_mj.cli.COMMANDS`, nested ones
  included) and every argument is given a value its type must refuse: ``nan`` or ``1.5`` for numbers, a seed
  past ``2**32``, an unknown name for a choice, a path inside a file for an output, a missing file for an input.
  An option added later is covered without editing this file, and :func:`test_every_argument_is_checked_by_its_type`
  fails on one whose type would let a bad value through (a bare ``float`` takes ``nan``);
* written out: values that parse but are wrong in context — a target at range 0, a grid past
  :data:`usv_mj.planning.grid.MAX_GRID_CELLS`, a scenario count past :data:`usv_mj.cli.args.MAX_SCENARIO_COUNT`,
  a physical range a config refuses — each next to the otherwise valid arguments of its command.

Everything runs in-process through :func:`usv_mj.cli.main` in a temporary working folder holding only
``notes.txt`` and ``folder/``, so a stray run folder, plot or log would show in the listing; two probes go
through a real ``python -m usv_mj.cli`` process to see what a shell sees.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from usv_mj import cli
from usv_mj.cli import args as types

REPO = Path(__file__).resolve().parent.parent

#: Destinations that are paths: they must be typed by one of the path types of usv_mj.cli.args.
PATH_DESTS = {"out", "plot", "trajectory", "thumbnail", "episode", "file", "resume"}
PATH_TYPES = {"input_file", "input_dir", "output_file", "output_dir"}


def arguments():
    """``(command words, action)`` for every argument of every sub-command (help and sub-command actions left out)."""
    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield from walk(sub, (*prefix, name))
            elif not isinstance(action, argparse._HelpAction) and prefix:
                yield prefix, action

    return list(walk(cli.build_parser(), ()))


def label(prefix, action) -> str:
    return " ".join([*prefix, action.option_strings[0] if action.option_strings else action.dest])


def bad_values(action) -> list[tuple[str, str]]:
    """``(value, part of the refusal)`` pairs the action's type or choices must refuse; none for a flag or an
    unchecked free-form string."""
    if action.nargs == 0:
        return []
    if action.choices:
        return [("no-such-name", "invalid choice: 'no-such-name'")]
    kind = getattr(action.type, "__name__", None)
    if action.type is types.seed:
        return [(text, "must be an integer in [0, 4294967295]") for text in ("-1", "4294967296")]
    if kind == "output_file":  # with a suffix it accepts, so that the folder is what is refused
        suffix = action.type.suffixes[0] if action.type.suffixes else ".csv"
        return [(f"notes.txt/x{suffix}", "'notes.txt' is a file"), (f"missing/x{suffix}", "folder 'missing' of"),
                ("folder", "'folder' is a folder")]
    return {"number": [("nan", "must be a finite number"), ("inf", "must be a finite number"),
                       ("abc", "must be a finite number")],
            "integer": [("1.5", "must be an integer"), ("abc", "must be an integer")],
            "int": [("abc", "invalid int value"), ("1e3", "invalid int value")],
            "output_dir": [("notes.txt", "'notes.txt' is a file"), ("notes.txt/run", "'notes.txt' is a file")],
            "input_file": [("missing.npz", "no file 'missing.npz'"), ("folder", "'folder' is a folder")],
            "input_dir": [("missing", "no folder 'missing'"), ("notes.txt", "'notes.txt' is a file")]}.get(kind, [])


def generated_cases() -> list:
    cases = []
    for prefix, action in arguments():
        count = action.nargs if isinstance(action.nargs, int) else 1
        for value, match in bad_values(action):
            argv = [*prefix, *action.option_strings[:1], *[value] * count]
            cases.append(pytest.param(argv, f"argument {label(prefix, action).split(' ')[-1]}: {match}"
                                      if action.option_strings else match, id=f"{label(prefix, action)}={value}"))
    return cases


#: Seconds a refusal may take (the first one imports every command); longer means the command started work.
REFUSAL_S = 20.0


class StartedWork(Exception):
    """Raised by the alarm of :func:`place`: the command was still busy after ``REFUSAL_S``."""


@pytest.fixture
def place(tmp_path, monkeypatch):
    """An empty working folder but for ``notes.txt`` (a file) and ``folder/`` (an empty folder), with an alarm
    that stops a command still running after ``REFUSAL_S`` (a bad value that was not refused up front)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("not a folder, not an episode, not a scenario\n")
    (tmp_path / "folder").mkdir()

    def alarm(signum, frame):
        raise StartedWork(f"still running after {REFUSAL_S:g} s: the bad value was not refused before the work")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, REFUSAL_S)
    yield tmp_path
    signal.setitimer(signal.ITIMER_REAL, 0.0)
    signal.signal(signal.SIGALRM, previous)


def tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def command(argv: list[str]) -> str:
    """``usv-mj`` and the command words of ``argv`` (``usv-mj scenarios generate``)."""
    return " ".join(["usv-mj", *argv[:2 if argv[0] == "scenarios" else 1]])


def refused(argv: list[str], place: Path, capsys) -> str:
    """Run ``usv-mj argv``; assert exit 2, one stderr line, no stdout, no file written; return the line."""
    before = tree(place)
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert code == 2, f"exit {code}, stderr {err!r}"
    assert out == "", out
    assert err.count("\n") == 1 and err.endswith("\n") and err.startswith(f"{command(argv)}: error: "), err
    assert tree(place) == before, "files left behind"
    return err


def test_every_argument_is_checked_by_its_type():
    """No bare ``float`` (it takes nan and inf), one seed type everywhere, and a path type on every path."""
    problems = []
    for prefix, action in arguments():
        kind = getattr(action.type, "__name__", None)
        if action.type is float:
            problems.append(f"{label(prefix, action)}: type=float takes nan/inf; use types.finite or types.number")
        if action.dest == "seed" and action.type is not types.seed:
            problems.append(f"{label(prefix, action)}: a seed must be typed types.seed (0 <= seed < 2**32)")
        if action.dest in PATH_DESTS and kind not in PATH_TYPES:
            problems.append(f"{label(prefix, action)}: a path must be typed by a path type of usv_mj.cli.args")
    assert not problems, "\n".join(problems)


def test_the_walk_reaches_every_command():
    commands = {prefix[0] for prefix, _ in arguments()}
    assert commands >= {"maneuver", "colregs", "plan", "render", "scenarios", "simulate", "evaluate"}
    assert len(generated_cases()) > 60


@pytest.mark.parametrize(("argv", "match"), generated_cases())
def test_a_value_its_type_refuses(argv, match, place, capsys):
    assert match in refused(argv, place, capsys)


COLREGS = ["colregs", "--own", "0", "0", "5", "0"]
PLAN = ["plan", "--start", "20", "20", "--goal", "980", "950"]
SIMULATE = ["simulate", "--task", "open_ocean", "--episodes", "1"]
EVALUATE = ["evaluate", "--suite", "edge_cases", "--episodes", "1"]

#: (argv, a part of the expected message): values that pass their type but not the command or its config.
IN_CONTEXT = [
    # maneuver
    (["maneuver", "all", "--plot", "trial.png"], "'all' writes every CSV and plot into --out"),
    (["maneuver", "speed", "--vessel", "otter", "--vessel", "heavy", "--trajectory", "t.csv"], "single --vessel"),
    (["maneuver", "zigzag", "--angle", "1e300"], "angle_deg"),
    (["maneuver", "speed", "--duration", "1e12"], "duration"),
    (["maneuver", "drift", "--current-speed", "1e9"], "--current-speed: must be a finite number in [0, 5] m/s"),
    (["maneuver", "speed", "--shaft-speeds", "1e9", "1e9"], "shaft"),
    (["maneuver", "speed", "--plot", "trial.jpg"], "must end in .png or .pdf or .svg"),
    # colregs: no NaN or Infinity can reach the JSON
    ([*COLREGS, "--target", "0", "0", "3", "90", "--json"], "range 0 m"),
    ([*COLREGS, "--target", "1e200", "0", "5", "180", "--json"], "--target[0] north must be a finite number in"),
    (["colregs", "--own", "0", "0", "1e308", "0", "--target", "100", "0", "5", "180"], "--own speed"),
    ([*COLREGS, "--target", "100", "0", "5", "1e300"], "--target[0] course"),
    ([*COLREGS, "--target", "100", "0", "5", "180", "--dcpa-threshold", "0"], "dcpa_threshold_m"),
    ([*COLREGS, "--target", "100", "0", "5", "180", "--head-on-half-width", "90"], "head_on_half_width_deg"),
    # plan: memory is bounded before a cell is allocated
    ([*PLAN, "--resolution", "0.001"], "more than the limit of 4,000,000"),
    ([*PLAN, "--map-size", "1e300", "1e300", "--resolution", "1e-300"], "more than the limit"),
    ([*PLAN, "--resolution", "0"], "resolution"),
    ([*PLAN, "--margin", "-1"], "safety_margin"),
    ([*PLAN, "--map-size", "0", "1000"], "map_size"),
    (["plan", "--start", "-5", "20", "--goal", "980", "950"], "outside the map"),
    ([*PLAN, "--circle", "980", "950", "50"], "goal"),
    ([*PLAN, "--polygon", "1", "2", "3"], "--polygon 0 needs an even count"),
    ([*PLAN, "--circle", "500", "500", "-3"], "radius > 0"),
    ([*PLAN, "--plot", "plan.jpg"], "must end in .png or .pdf or .svg"),
    # render: the options are checked before the episode is read, the episode before a frame is drawn
    (["render", "notes.txt"], "is not a usv-mj episode"),
    (["render", "notes.txt", "--width", "321"], "width"),
    (["render", "notes.txt", "--fps", "-1"], "fps"),
    (["render", "notes.txt", "--out", "video.avi"], "must end in .mp4"),
    (["render", "notes.txt", "--thumbnail", "frame.jpg"], "must end in .png"),
    # scenarios
    (["scenarios", "generate", "--count", "100000000"], "100000"),
    (["scenarios", "generate", "--count", "0"], "--count"),
    (["scenarios", "generate", "--workers", "0"], "--workers"),
    (["scenarios", "generate", "--start-index", "-1"], "--start-index"),
    (["scenarios", "generate", "--distribution", "no-such-distribution"], "no-such-distribution"),
    (["scenarios", "show", "notes.txt"], "notes.txt"),
    # simulate and evaluate: refused before a run folder exists
    ([*SIMULATE, "--time-limit", "nan"], "--time-limit"),
    ([*SIMULATE, "--time-limit", "-5"], "--time-limit"),
    ([*SIMULATE, "--num-envs", "0"], "--num-envs"),
    ([*SIMULATE, "--episodes", "0"], "--episodes"),
    ([*SIMULATE, "--seed", "-1"], "--seed"),
    ([*SIMULATE, "--out", "notes.txt"], "is a file"),
    ([*EVALUATE, "--videos", "-1"], "--videos"),
    ([*EVALUATE, "--seed", "4294967296"], "--seed"),
    ([*EVALUATE, "--out", "notes.txt/run"], "is a file"),
]


@pytest.mark.parametrize(("argv", "match"), IN_CONTEXT, ids=[" ".join(a)[:70] for a, _ in IN_CONTEXT])
def test_a_value_wrong_in_context(argv, match, place, capsys):
    assert match in refused(argv, place, capsys)


def test_seeds_share_one_range_on_every_command(place, capsys):
    """The largest seed parses on every command that takes one, and one more is refused by each."""
    seeded = [prefix for prefix, action in arguments() if action.dest == "seed"]
    assert {p[0] for p in seeded} >= {"scenarios", "simulate", "evaluate"}
    parser = cli.build_parser()
    for prefix in seeded:
        required = {"simulate": ["--task", "open_ocean"], "evaluate": ["--suite", "edge_cases"]}.get(prefix[0], [])
        assert parser.parse_args([*prefix, *required, "--seed", "4294967295"]).seed == 2**32 - 1
        refused([*prefix, *required, "--seed", "4294967296"], place, capsys)


def test_colregs_json_is_strict_at_the_edges_of_every_range(capsys):
    """The extremes of every accepted range (usv_mj.cli.colregs._FIELDS: ±100 km, 0 to 100 m/s, ±360 deg, a
    millimetre apart, nearly no relative motion) still give finite numbers: the output parses as strict JSON."""
    import json

    for own, target in [(["-100000", "-100000", "100", "-360"], ["100000", "100000", "100", "360"]),
                        (["0", "0", "0", "0"], ["0", "0.001", "1e-300", "45"]),
                        (["0", "0", "100", "0"], ["0.001", "0", "100", "1e-9"])]:
        assert cli.main(["colregs", "--own", *own, "--target", *target, "--json"]) == 0
        rows = json.loads(capsys.readouterr().out, parse_constant=lambda name: pytest.fail(f"{name} in the JSON"))
        assert len(rows) == 1 and all(v is None or isinstance(v, (float, str)) for v in rows[0].values())


@pytest.mark.parametrize(("argv", "match"), [
    (["plan", "--start", "1", "1", "--goal", "9", "9", "--resolution", "nan"], "argument --resolution: must be"),
    (["colregs", "--own", "0", "0", "5", "0", "--target", "0", "0", "5", "0", "--json"], "range 0 m"),
])
def test_a_real_process_prints_one_line_and_exits_2(argv, match, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    done = subprocess.run([sys.executable, "-m", "usv_mj.cli", *argv], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, env=env)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and match in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert list(tmp_path.iterdir()) == []
