"""Argument types of the ``usv-mj`` command line: every value is checked while it is parsed, before any work.

Each public name here is an ``argparse`` ``type=`` callable (or returns one). A bad value raises
:class:`argparse.ArgumentTypeError`, which the parser of :func:`usv_mj.cli.build_parser` reports as one line,
``usv-mj <command>: error: argument --x: <why> (see usv-mj <command> --help)``, with exit status 2 — before a
file or folder has been created. For example::

    parser.add_argument("--seed", type=args.seed, default=0)
    parser.add_argument("--count", type=args.integer(1, args.MAX_SCENARIO_COUNT), default=100)
    parser.add_argument("--time-limit", type=args.number(0.0, low_open=True, unit="s"))
    parser.add_argument("--plot", type=args.output_file(*args.IMAGE_SUFFIXES))
    parser.add_argument("--out", type=args.output_dir)
    parser.add_argument("episode", type=args.input_file)
    parser.add_argument("--resume", type=args.input_dir)

Physical ranges that a config dataclass already validates (``OccupancyGridConfig``, ``ColregsConfig``,
``RenderOptions``, task configs) are not repeated here: give such options ``type=args.finite`` and let the
dataclass name the field and its range; :func:`usv_mj.cli.main` turns its ``ValueError`` into the same one line.

Paths are checked without touching the file system: nothing is created or opened while parsing. ``os.access``
decides writability, so a check can pass and the write still fail (a full disk, a race); such an ``OSError`` is
reported as one line too, by :func:`usv_mj.cli.main`.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path

from usv_mj.sim.rng import SEED_BOUND
from usv_mj.validation import check_range

__all__ = [
    "IMAGE_SUFFIXES", "MAX_SCENARIO_COUNT", "SEED_BOUND", "VIDEO_SUFFIXES", "finite", "input_dir", "input_file",
    "integer", "number", "output_dir", "output_file", "seed",
]

#: Most scenarios one ``usv-mj scenarios generate`` writes: twice the paper's 50,000-scenario Stage-1 dataset
#: (§5.1). Each is a JSON file of about 6 kB and a manifest row held in memory until the end, so this bounds a run
#: to about 0.6 GB of disk and 0.2 GB of memory. Larger datasets: several runs with ``--start-index``.
MAX_SCENARIO_COUNT = 100_000

#: File name endings of the pictures the commands write (matplotlib picks the format from them).
IMAGE_SUFFIXES = (".png", ".pdf", ".svg")

#: File name endings of the videos the commands write (H.264 in MP4, see :mod:`eval.video`).
VIDEO_SUFFIXES = (".mp4",)


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """A type for a decimal integer in ``[low, high]`` (``high=None``: no upper bound)."""
    allowed = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"

    def parse(text: str) -> int:
        value = _parse(int, text)
        if not isinstance(value, int) or value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(_shorten(f"must be {allowed}, got {text!r}"))
        return value

    parse.__name__ = "integer"
    return parse


#: Seeds are integers in ``[0, 2**32)`` (:data:`usv_mj.sim.rng.SEED_BOUND`), the same on every command.
seed = integer(0, SEED_BOUND - 1)


def number(low: float = -math.inf, high: float = math.inf, *, low_open: bool = False, high_open: bool = False,
           unit: str = "") -> Callable[[str], float]:
    """A type for a finite float in the interval from ``low`` to ``high`` (closed ends unless ``*_open``)."""
    low_open, high_open = low_open or low == -math.inf, high_open or high == math.inf

    def parse(text: str) -> float:
        return _in_range(_parse(float, text), low, high, low_open=low_open, high_open=high_open, unit=unit)

    parse.__name__ = "number"
    return parse


#: A type for any finite float (``nan`` and ``inf`` refused); the range is checked by the config it goes into.
finite = number()


def _parse(kind: type, text: str) -> int | float | str:
    """``kind(text)`` (decimal for ``int``), or ``text`` itself when it does not parse (refused by the range check)."""
    try:
        return int(text, 10) if kind is int else kind(text)
    except ValueError:
        return text


def _in_range(value, low: float, high: float, **interval) -> int | float:
    """``value`` if :func:`usv_mj.validation.check_range` accepts it, else its message as an argparse error."""
    try:
        return check_range("", "", value, low, high, **interval)
    except ValueError as error:  # "<owner>.<name> must be ..., got ...": the option is named by argparse
        raise argparse.ArgumentTypeError(_shorten("must be" + str(error).partition(" must be")[2])) from None


def _shorten(message: str, limit: int = 160) -> str:
    """``message``, cut to about ``limit`` characters (a pasted megabyte of digits stays one short line)."""
    return message if len(message) <= limit else message[:limit - 4] + " ..."


def input_file(text: str) -> Path:
    """A type for a file to read: it must exist, be a regular file (not a folder) and be readable."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"no file {text!r}")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file" if path.is_dir()
                                         else f"{text!r} is not a regular file")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is not readable (permission denied)")
    return path


def input_dir(text: str) -> Path:
    """A type for a folder to read (a run folder to resume, a dataset): it must exist and be a folder."""
    path = Path(text)
    if not path.is_dir():
        why = f"{text!r} is a file, not a folder" if path.exists() else f"no folder {text!r}"
        raise argparse.ArgumentTypeError(why)
    if not os.access(path, os.R_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"folder {text!r} is not readable (permission denied)")
    return path


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """A type for a file to write: not a folder; its folder must exist and be writable; one of ``suffixes``.

    An existing file is overwritten, so it must be writable. With no ``suffixes`` any name is allowed; the
    returned type keeps them, lower-case, as ``.suffixes``.
    """
    wanted = tuple(s.lower() for s in suffixes)

    def parse(text: str) -> Path:
        path = Path(text)
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder; give a file name")
        if wanted and path.suffix.lower() not in wanted:
            raise argparse.ArgumentTypeError(f"{text!r} must end in {' or '.join(wanted)}")
        folder = path.parent
        if not folder.is_dir():
            ancestor = folder if folder.exists() else _existing_ancestor(folder)
            raise argparse.ArgumentTypeError(
                f"{str(ancestor)!r} is a file, so {text!r} cannot be written inside it" if not ancestor.is_dir()
                else f"folder {str(folder)!r} of {text!r} does not exist")
        if path.exists() and not os.access(path, os.W_OK):
            raise argparse.ArgumentTypeError(f"{text!r} exists and is not writable (permission denied)")
        if not path.exists() and not os.access(folder, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"cannot create {text!r}: folder {str(folder)!r} is not writable")
        return path

    parse.__name__, parse.suffixes = "output_file", wanted
    return parse


def output_dir(text: str) -> Path:
    """A type for a folder to write into: a folder or not there yet, inside a writable folder.

    Missing parent folders are allowed (the command creates them); whether an existing folder may be reused
    is the run folder's rule (:mod:`usv_mj.runs`), not checked here.
    """
    path = Path(text)
    if path.exists():
        if not path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"folder {text!r} is not writable (permission denied)")
        return path
    ancestor = _existing_ancestor(path)
    if not ancestor.is_dir():
        raise argparse.ArgumentTypeError(f"{str(ancestor)!r} is a file, so folder {text!r} cannot be made inside it")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot create folder {text!r}: {str(ancestor)!r} is not writable")
    return path


def _existing_ancestor(path: Path) -> Path:
    """The nearest of ``path``'s parents that exists (``.`` for a relative path with none)."""
    for parent in path.parents:
        if parent.exists():
            return parent
    return Path(".")
