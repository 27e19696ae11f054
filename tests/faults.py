"""What the fault tests (tests/test_faults_*.py) share: the command line as a subprocess, waiting on it, refusals.

Refusals (``refused``), child processes (``spawn``, ``wait_for_line``, ``wait_gone``) are tests/cli_helpers.py's,
re-exported; the helpers below are the fault tests' own.
"""

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from cli_helpers import CLI, refused, spawn, wait_for_line, wait_gone  # noqa: F401  (shared with the CLI tests)


def cli(args, timeout=120, **kw) -> subprocess.CompletedProcess:
    """``sliding-force ARGS`` run to its end."""
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True, timeout=timeout, **kw)


def children(pid, n, timeout=120.0):
    """The pids of the descendants of ``pid`` once it has at least ``n`` children."""
    psutil = pytest.importorskip("psutil")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(psutil.Process(pid).children()) >= n:
            return [c.pid for c in psutil.Process(pid).children(recursive=True)]
        time.sleep(0.1)
    raise AssertionError(f"process {pid} did not start {n} children within {timeout} s")


def kill_a_worker(args, *, workers=2, after=0.3, timeout=180):
    """Run ``sliding-force ARGS`` (a command with a pool of ``workers``), SIGKILL one of its workers ``after``
    seconds after they start, and wait for the command's end.

    Returns:
        ``(returncode, victim pid, stdout, stderr, what the victim was)``.
    """
    psutil = pytest.importorskip("psutil")
    proc = spawn(args)
    try:
        victim = children(proc.pid, workers)[0]
        time.sleep(after)
        seen = f"victim {psutil.Process(victim).cmdline()} of {psutil.Process(victim).ppid()} (command {proc.pid})"
        os.kill(victim, signal.SIGKILL)
        stdout, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, victim, stdout, err, seen


def small_disk_script(mount: Path, size_kb: int, script: str) -> subprocess.CompletedProcess:
    """Run the shell ``script`` with a ``size_kb`` tmpfs mounted on ``mount`` (a private mount namespace).

    Skips the test where unprivileged user namespaces are not allowed.
    """
    if not shutil.which("unshare") or subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode:
        pytest.skip("no unprivileged mount namespace (unshare -rm) to mount a small tmpfs")
    mount.mkdir(parents=True, exist_ok=True)
    body = f"set -u\nmount -t tmpfs -o size={size_kb}k tmpfs {mount} || exit 99\n{script}\n"
    return subprocess.run(["unshare", "-rm", "sh", "-c", body], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "SF": " ".join(f"'{c}'" for c in CLI)})
