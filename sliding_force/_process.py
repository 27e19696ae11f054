"""Child processes that die with their parent, and SIGTERM as Ctrl-C.

A sweep's pool workers and the viewer's Meshcat server are children of the
command; if the command is killed (even by ``kill -9``) they must not live
on, holding cores or a port.  On Linux the kernel does that for us:
``prctl(PR_SET_PDEATHSIG, sig)`` asks it to send ``sig`` to the child when
its parent thread exits.  Elsewhere :func:`die_with_parent` does nothing and
the parent's handlers (pool shutdown, server terminate) are the only guard.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

__all__ = ["die_with_parent", "worker_initializer", "sigterm_as_interrupt", "restore_handlers", "interrupt_signal"]

_PR_SET_PDEATHSIG = 1
_received: list[int] = []


def die_with_parent(sig: int = signal.SIGKILL, parent: int | None = None) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent exits (Linux; else ``False``).

    Args:
        sig: The signal (default ``SIGKILL``: nothing can catch it).
        parent: The pid the parent had; if it is already gone, exit at once.

    Returns:
        Whether the request was made.
    """
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)  # this process's own symbols, libc's among them (find_library runs ldconfig)
    if libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
        return False
    if parent is not None and os.getppid() != parent:  # the parent died before the request
        os._exit(1)
    return True


def worker_initializer(parent: int) -> None:
    """Pool worker set-up: die with ``parent``; leave Ctrl-C and SIGTERM to the parent, which ends the pool."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})  # the parent blocks them to fork
    die_with_parent(signal.SIGKILL, parent)


def _raise_interrupt(signum, frame):
    _received.append(signum)
    raise KeyboardInterrupt(signal.Signals(signum).name)


def sigterm_as_interrupt() -> dict:
    """Make SIGTERM raise ``KeyboardInterrupt`` like Ctrl-C, so that one code path stops a run cleanly.

    Returns:
        The previous handlers, for :func:`restore_handlers`.
    """
    _received.clear()
    old = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)}
    signal.signal(signal.SIGTERM, _raise_interrupt)
    signal.signal(signal.SIGINT, _raise_interrupt)
    return old


def restore_handlers(old: dict) -> None:
    """Put back the handlers :func:`sigterm_as_interrupt` replaced."""
    for s, handler in old.items():
        signal.signal(s, handler)


def interrupt_signal() -> int:
    """The signal behind the last ``KeyboardInterrupt`` (``SIGINT`` unless SIGTERM was received)."""
    return _received[-1] if _received else int(signal.SIGINT)
