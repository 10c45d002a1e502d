"""Child processes that end with their parent, even when the parent is killed. Plain Python.

Why: the launcher stops its nodes itself when it ends, but a SIGKILL (or an OOM kill) gives it
no chance to, and the nodes then ran on as orphans, flying a vehicle nobody watches and
blocking the ROS domain for the next run. Linux's ``PR_SET_PDEATHSIG`` (prctl(2)) asks the
kernel to send a signal to a process when its parent dies; it is set in the child between
fork and exec (a ``subprocess`` preexec_fn) and survives the exec.

The signal is SIGTERM: every node ends on it as on Ctrl-C (the recorder drains and closes its
bag). Two details of prctl(2) matter: the signal comes when the parent *thread* that forked
the child ends (the launcher starts its nodes from its main thread), and a parent that died
before the child's prctl call sends nothing, so the child checks its parent pid after the call
and signals itself if the parent is already gone. Elsewhere than Linux nothing is set.
"""

from __future__ import annotations

from collections.abc import Callable
import ctypes
import ctypes.util
import os
import signal

#: prctl(2) option: the signal sent to this process when its parent dies.
PR_SET_PDEATHSIG = 1


def _load_prctl() -> Callable[..., int] | None:
    """libc's prctl, resolved in the parent (a child between fork and exec should not load
    libraries); None where there is none (not Linux)."""
    if not os.uname().sysname == 'Linux':
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        prctl = libc.prctl
    except (OSError, AttributeError):
        return None
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                      ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl


_PRCTL = _load_prctl()


def supported() -> bool:
    """True where a child can be told to end with its parent (Linux)."""
    return _PRCTL is not None


def die_with_parent(signal_number: int = signal.SIGTERM,
                    then: Callable[[], None] | None = None) -> Callable[[], None]:
    """A subprocess preexec_fn: ``then`` (e.g. resetting the child's signals), then ask for
    ``signal_number`` when the process calling this (the parent-to-be) dies.

    Call it in the thread that starts the child: the death signal follows that thread.
    """
    parent = os.getpid()
    prctl = _PRCTL

    def preexec() -> None:
        if then is not None:
            then()  # first: a blocked or ignored SIGTERM would make the death signal moot
        if prctl is None:
            return
        prctl(PR_SET_PDEATHSIG, int(signal_number), 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the request: nothing would come
            os.kill(os.getpid(), signal_number)
    return preexec
