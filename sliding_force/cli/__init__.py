"""The ``sliding-force`` command line.

One module per sub-command, each with ``register(subparsers)``; this file only
assembles them, so that adding a command touches one line here.  argparse
suffices: typed options and sub-commands with no extra dependency.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "build_parser", "error_line"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS = [
    "paper",
    "sweep",
    "compare",
    "view",
    "play",
    "run",
    "tune",
]


def build_parser(commands=None) -> argparse.ArgumentParser:
    """The command line's parser.

    Args:
        commands: The sub-commands whose options it holds (default: every one).  The others are there by
            name and summary only (each module's ``SUMMARY``: what ``sliding-force --help`` lists), without
            importing what their options' help needs (the recipe's defaults, the controllers, the engine).
    """
    parser = argparse.ArgumentParser(
        prog="sliding-force",
        description="Cartesian sliding PD force-position control of robot arms on rigid surfaces.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"sliding-force {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMANDS:
        module = importlib.import_module(f"{__name__}.{name}")
        if commands is None or not set(module.SUMMARY).isdisjoint(commands):
            module.register(sub)
        else:
            for command, summary in module.SUMMARY.items():
                sub.add_parser(command, help=summary)
    return parser


def _command_named(argv) -> set[str]:
    """The sub-command ``argv`` names: its first word that is not an option (the top level takes none with a
    value), as a set; empty when there is none (``--help``, ``--version``)."""
    return {next((a for a in argv if not a.startswith("-")), "")} - {""}


def error_line(exc: BaseException) -> str:
    """The one line ``sliding-force: error: ...`` that stands for ``exc`` (its message on one line)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"sliding-force: error: {text}"


def main(argv=None) -> int:
    """Entry point of ``sliding-force``; returns the exit code.

    Exit codes: 0 done, 1 a run stopped early (diverged) or a sweep left runs
    undone, 2 refused input (one ``error:`` line, no traceback: any
    :class:`~sliding_force.errors.SlidingForceError`, ``ValueError`` or
    ``OSError``), 130 / 143 interrupted by Ctrl-C / SIGTERM (what was computed
    is saved first; SIGTERM is handled as Ctrl-C).

    Warnings are ``sliding-force: warning: ...`` lines on stderr; the package's
    deprecations (an older option or sweep-parameter name, naming its recipe key)
    come after the command's output, and not at all when the input is refused
    (that one ``error:`` line is all a refusal prints).
    """
    import warnings

    from .._process import interrupt_signal, restore_handlers, sigterm_as_interrupt
    from ..errors import SlidingForceError

    deprecations: list[str] = []

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, DeprecationWarning):
            deprecations.append(str(message))
        else:
            _show_warning(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():  # the parser reads older option names too
        warnings.filterwarnings("default", category=DeprecationWarning, module="sliding_force")
        warnings.showwarning = show
        argv = sys.argv[1:] if argv is None else list(argv)
        args = build_parser(_command_named(argv)).parse_args(argv)
    handlers = sigterm_as_interrupt()
    shown = warnings.showwarning
    warnings.showwarning = show
    refused = False
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("default", category=DeprecationWarning, module="sliding_force")
            warnings.showwarning = show
            return int(args.func(args) or 0)
    except (SlidingForceError, ValueError, OSError) as exc:
        refused = True
        print(error_line(exc), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        import signal

        sig = interrupt_signal()
        print(f"sliding-force: interrupted ({signal.Signals(sig).name})", file=sys.stderr)
        return 128 + sig
    finally:
        if not refused:
            for text in dict.fromkeys(deprecations):
                _show_warning(text, DeprecationWarning, "", 0)
        restore_handlers(handlers)
        warnings.showwarning = shown


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"sliding-force: warning: {message}", file=sys.stderr if file is None else file)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
