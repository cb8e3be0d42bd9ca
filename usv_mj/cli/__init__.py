"""The ``usv-mj`` command line: one entry point, one module per sub-command.

Each module in :data:`COMMANDS` exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a callable taking the parsed ``argparse.Namespace`` and returning an exit code.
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
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="usv-mj",
        description="usv-mj: a MuJoCo physics-fidelity toolkit for unmanned surface vehicles.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as error:  # user errors: one clear line, no traceback
        print(f"usv-mj {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
