"""Helpers of the command-line tests: refusals, subprocesses, ports, spec files.

Refusals are checked in-process through ``main`` (exit code 2 and one ``error:`` line); what only a
process shows (signals, exit codes 130/143, children outliving their parent, listening sockets, locks
between two processes) is checked on ``sliding-force`` run as a subprocess (those tests are ``slow``).
"""

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sliding_force.cli import main

ROOT = Path(__file__).resolve().parents[1]

PAPER_URDF = (ROOT / "urdf" / "paper_2dof.urdf").read_text()

CLI = [sys.executable, "-c", "import sys; from sliding_force.cli import main; sys.exit(main())"]

QUICK = ["--duration", "0.02", "--quiet", "--no-figures"]

SAMPLED_TOML = ('duration = 1.05\ncontrol = "sampled"\nperiod = 1e-3\ndt = 1e-3\nswitching = "tanh"\n'
                "gain_eps_p = 0.01\ngain_eps_f = 0.01")

def refused(capsys, argv, match):
    """``main(argv)`` refuses with exit code 2 and exactly one ``error:`` line containing ``match``, nothing else
    on stderr (no ``work:`` line either: a refusal comes before the work starts). ``argv`` may hold paths."""
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("sliding-force: error: "), err
    assert match in lines[0], lines[0]
    return lines[0]

def spawn(args, **kw):
    return subprocess.Popen(CLI + [str(a) for a in args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kw)

def wait_for_line(stream, text, timeout=60.0):
    """Read ``stream`` until a line containing ``text``; return the lines read."""
    import selectors

    sel = selectors.DefaultSelector()
    sel.register(stream, selectors.EVENT_READ)
    seen, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sel.select(timeout=0.5):
            line = stream.readline()
            if not line:
                break
            seen.append(line)
            if text in line:
                return seen
    raise AssertionError(f"no line with {text!r} within {timeout} s; got {seen}")

def wait_gone(pids, timeout=10.0):
    """Wait until none of ``pids`` runs (zombies count as gone), else fail after ``timeout`` [s]."""
    psutil = pytest.importorskip("psutil")
    deadline = time.monotonic() + timeout
    alive = list(pids)
    while time.monotonic() < deadline:
        alive = [p for p in pids if psutil.pid_exists(p) and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        if not alive:
            return
        time.sleep(0.1)
    raise AssertionError(f"processes {alive} outlived their parent")

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]

def spec_file(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path

def listening(pid):
    psutil = pytest.importorskip("psutil")
    procs = [psutil.Process(pid)] + psutil.Process(pid).children(recursive=True)
    socks = []
    for p in procs:
        socks += [c for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    return procs, socks

def urdf(tmp_path, old, new):
    path = tmp_path / "arm.urdf"
    text = PAPER_URDF.replace(old, new, 1)
    assert text != PAPER_URDF
    path.write_text(text)
    return str(path)
