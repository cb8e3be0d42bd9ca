"""The ``usv-mj`` command line: one entry point, one module per sub-command.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed ``argparse.Namespace`` and returning an exit code. Argument values
are checked while parsing by the types of :mod:`usv_mj.cli.args`.

Exit status: 0 on success, 2 on bad input — a bad argument, or a ``ValueError`` (a config naming its field and
range) or ``OSError`` (a file that cannot be read or written) raised by the command — reported as exactly one
line on stderr, ``usv-mj <command>: error: <what is wrong>``, never a traceback. Any other exception is a bug
and keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering by default; must precede the first mujoco import

#: Sub-command modules, in the order ``usv-mj --help`` lists them.
COMMANDS = [
    "usv_mj.cli.maneuver",
    "usv_mj.cli.colregs",
    "usv_mj.cli.plan",
    "usv_mj.cli.render",
    "usv_mj.cli.scenarios",
    "usv_mj.cli.evaluate",
    "usv_mj.cli.train",
]


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that reports a usage error as one line (the usage stays in ``--help``)."""

    def error(self, message: str):
        """Print ``<prog>: error: <message> (see <prog> --help)`` on stderr and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(message: object) -> str:
    """``message`` as a single line: its lines joined with "; "."""
    return "; ".join(line.strip() for line in str(message).splitlines() if line.strip())


def build_parser() -> argparse.ArgumentParser:
    """The ``usv-mj`` parser with every sub-command of :data:`COMMANDS` (sub-parsers are :class:`Parser` too)."""
    parser = Parser(
        prog="usv-mj",
        description="usv-mj: a MuJoCo physics-fidelity toolkit for unmanned surface vehicles.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    _name_commands(parser)
    return parser


def _name_commands(parser: argparse.ArgumentParser) -> None:
    """Give every sub-command's namespace ``prog`` (``usv-mj scenarios generate``), for its error lines."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                sub.set_defaults(prog=sub.prog)
                _name_commands(sub)


def main(argv: list[str] | None = None) -> int:
    """Run ``usv-mj`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status (see the module doc)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exit_:  # --help (0) or a bad argument (2), already reported by Parser
        return exit_.code if isinstance(exit_.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except argparse.ArgumentTypeError as error:  # a derived default path, checked with the type of its option
        return _fail(args, str(error))
    except ValueError as error:  # a config or input file naming the bad field and its range
        return _fail(args, str(error))
    except OSError as error:  # a file that cannot be read or written (permissions, a folder, a full disk)
        return _fail(args, _describe_os_error(error))


def _fail(args: argparse.Namespace, message: str) -> int:
    print(f"{args.prog}: error: {one_line(message)}", file=sys.stderr)
    return 2


def _describe_os_error(error: OSError) -> str:
    """``'<file>': <reason>`` for an OSError with a file name and an errno reason, else its message."""
    if error.filename is not None and error.strerror:
        return f"{str(error.filename)!r}: {error.strerror[0].lower()}{error.strerror[1:]}"
    return str(error)


if __name__ == "__main__":
    sys.exit(main())
