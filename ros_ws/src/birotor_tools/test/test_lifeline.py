"""Children that end with their parent (lifeline.py), with plain processes: no ROS."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from birotor_tools import lifeline

pytestmark = pytest.mark.skipif(not lifeline.supported(), reason='PR_SET_PDEATHSIG is Linux')

# A parent that starts a sleeping child with die_with_parent, prints the child's pid and
# waits to be killed.
PARENT = textwrap.dedent("""
    import subprocess, sys, time
    from birotor_tools.lifeline import die_with_parent
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(120)'],
                             preexec_fn=die_with_parent())
    print(child.pid, flush=True)
    time.sleep(120)
""")


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its new parent to reap it counts as ended)."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def test_a_child_ends_when_its_parent_is_killed():
    parent = subprocess.Popen([sys.executable, '-c', PARENT], stdout=subprocess.PIPE,
                              text=True, env=dict(os.environ))
    child = int(parent.stdout.readline())
    try:
        assert _alive(child)
        parent.kill()  # SIGKILL: the parent runs no code of its own after this
        parent.wait(10.0)
        deadline = time.monotonic() + 10.0
        while _alive(child) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert not _alive(child), 'the child outlived its parent'
    finally:
        for pid in (child, parent.pid):
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)


def test_then_runs_first_and_a_parent_gone_before_the_request_still_ends_the_child(
        monkeypatch):
    # In this process (no fork): 'then' runs, prctl is asked for SIGTERM, and a parent pid
    # that changed since die_with_parent was called (the parent died before the request)
    # makes the child signal itself.
    calls = []
    monkeypatch.setattr(lifeline, '_PRCTL', lambda *args: calls.append(('prctl', args)) or 0)
    preexec = lifeline.die_with_parent(then=lambda: calls.append(('then',)))
    killed = []
    monkeypatch.setattr(lifeline.os, 'kill', lambda pid, sig: killed.append((pid, sig)))
    monkeypatch.setattr(lifeline.os, 'getppid', lambda: -1)
    preexec()
    assert calls == [('then',), ('prctl', (lifeline.PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0))]
    assert killed == [(os.getpid(), signal.SIGTERM)]
