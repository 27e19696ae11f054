"""The ``sliding-force`` command line.

One module per sub-command, each with ``register(subparsers)``; this file only
assembles them, so that adding a command touches one line here.  argparse
suffices: typed options and sub-commands with no extra dependency.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "build_parser"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS = [
    "paper",
    "sweep",
    "compare",
    "view",
    "run",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sliding-force",
        description="Cartesian sliding PD force-position control of robot arms on rigid surfaces.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"sliding-force {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of ``sliding-force``; returns the exit code (2 for bad input)."""
    from ..errors import SlidingForceError

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (SlidingForceError, ValueError, FileNotFoundError) as exc:
        print(f"sliding-force: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
