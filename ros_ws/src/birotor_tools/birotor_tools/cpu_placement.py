"""Which CPUs each process of a run may use (Linux CPU affinity), and why.

Plain Python (no ROS). The launcher asks `plan_placement` for a placement, starts each process
with its CPUs (`affinity_preexec`: set between fork and exec, so every thread the process
creates, DDS threads included, inherits it) and reads back what each thread got
(`read_affinity`) into summary.json.

Why: in lock-step the simulator and the controller form a chain (odometry -> rotor command ->
next step) and the other processes (mode manager, planner, recorder, launcher) work beside it.
Left to the kernel on the project's 2-CPU machine, all of them migrate across both CPUs.
Putting the chain on one CPU and the others on the other made the stepping faster, with the
same flights to the digit (docs/performance.md):
- main demo: mean 5.9x -> 7.3x real time (ten runs each);
- case A: mean 6.3x -> 7.3x.
With the flight software composed in one process, the best split measured was the other way
round: the container alone on one CPU, and the simulator, recorder and launcher on the other
(case A mean 8.0x -> 8.7x; the main demo unchanged at 8.1x).

The recorder's batch period goes with the placement (`recorder_batch_period_s`): on a CPU
apart from the chain it takes every message on arrival, elsewhere in 5 ms batches.

The 'auto' policy applies only what was measured: exactly two usable CPUs. With one CPU
there is nothing to place; with three or more, placements were never measured here (the chain
on one CPU could then cost more than it saves), so the kernel decides. 'none' never pins.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
import os

from birotor_tools.record_node import DEFAULT_BATCH_PERIOD_S

POLICIES = ('auto', 'none')
LAYOUTS = ('separate', 'composed')

#: The processes of the lock-step chain (odometry -> rotor command -> next step) per layout.
CHAIN: dict[str, tuple[str, ...]] = {
    'separate': ('simulator', 'controller'),
    'composed': ('simulator', 'flight_software'),
}
#: The processes on the first and on the second of two CPUs, per layout (launcher names).
GROUPS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    'separate': (('simulator', 'controller'),
                 ('mode_manager', 'planner', 'recorder', 'launcher')),
    'composed': (('simulator', 'recorder', 'launcher'), ('flight_software',)),
}


@dataclass(frozen=True)
class Placement:
    """CPUs per process name (empty: nothing pinned) and the reason, for the logs."""

    policy: str
    cpus: Mapping[str, frozenset[int]] = field(default_factory=dict)
    reason: str = ''

    def cpus_of(self, name: str) -> frozenset[int] | None:
        """The CPUs of a process, None if it is left to the kernel."""
        return self.cpus.get(name)

    def as_dict(self) -> dict:
        """The plan as summary.json records it."""
        return {'policy': self.policy, 'reason': self.reason,
                'planned': {name: sorted(cpus) for name, cpus in sorted(self.cpus.items())}}


def usable_cpus() -> frozenset[int] | None:
    """The CPUs this process may run on, None where the OS has no CPU affinity (not Linux)."""
    if not hasattr(os, 'sched_getaffinity'):
        return None
    return frozenset(os.sched_getaffinity(0))


def plan_placement(policy: str, available: Iterable[int] | None, layout: str) -> Placement:
    """The placement for a run: ``policy`` in POLICIES, ``available`` CPUs, ``layout``."""
    if policy not in POLICIES:
        raise ValueError(f'cpu placement {policy!r}: expected one of {POLICIES}')
    if layout not in LAYOUTS:
        raise ValueError(f'process layout {layout!r}: expected one of {LAYOUTS}')
    if policy == 'none':
        return Placement(policy, reason='--cpu-placement none: left to the kernel')
    if available is None:
        return Placement(policy, reason='no CPU affinity on this OS: left to the kernel')
    cpus = sorted(set(available))
    if len(cpus) != 2:
        return Placement(policy, reason=(
            f'{len(cpus)} usable CPU(s): placement measured on 2 only, left to the kernel'))
    placed = {name: frozenset({cpu}) for group, cpu in zip(GROUPS[layout], cpus, strict=True)
              for name in group}
    return Placement(policy, placed, reason='2 usable CPUs: ' + ', '.join(
        f'{"+".join(group)} on CPU {cpu}' for group, cpu in zip(GROUPS[layout], cpus,
                                                                  strict=True)))


def recorder_batch_period_s(placement: Placement, layout: str) -> float:
    """How long the recorder lets messages queue between takes (its batch_period) [s].

    0 (each message taken on arrival) where the recorder has CPUs apart from the whole
    lock-step chain; the recorder's default (5 ms batches: fewer wake-ups on the CPUs it
    shares with the chain) elsewhere. Only the speed differs: the log times are the sim
    time of receipt either way (record_node.ReceiptClock). Measured, three pairs each, on
    arrival against 5 ms batches: pinned apart from the chain, the main demo 7.3-7.5x
    against 6.6-6.9x and case A 7.3-7.6x against 7.2-7.8x; where the recorder shared CPUs
    with the chain, batches were the faster (case A composed 8.1-8.7x against 8.9-9.4x,
    unpinned 5.8-6.2x against 6.2-6.5x).
    """
    recorder = placement.cpus_of('recorder')
    chain = [placement.cpus_of(name) for name in CHAIN[layout]]
    if recorder and all(cpus and recorder.isdisjoint(cpus) for cpus in chain):
        return 0.0
    return DEFAULT_BATCH_PERIOD_S


def affinity_preexec(cpus: frozenset[int] | None,
                     then: Callable[[], None] | None = None) -> Callable[[], None]:
    """A subprocess preexec_fn that pins the child to ``cpus`` (if any), then calls ``then``.

    A CPU set the kernel refuses (the usable CPUs changed since the plan) leaves the child
    where it was, running: the launcher's read-back then shows it and warns.
    """
    def preexec() -> None:
        if cpus:
            try:
                os.sched_setaffinity(0, cpus)
            except OSError:
                pass
        if then is not None:
            then()
    return preexec


def read_affinity(pid: int) -> list[int] | None:
    """The CPUs the threads of ``pid`` may use (their union, sorted); None if unreadable.

    Every thread is read (/proc/<pid>/task) because a thread's affinity is its own: a
    process pinned after its DDS threads started would show it here.
    """
    if not hasattr(os, 'sched_getaffinity'):
        return None
    try:
        tids = [int(t) for t in os.listdir(f'/proc/{pid}/task')]
    except OSError:
        tids = [pid]
    seen: set[int] = set()
    for tid in tids:
        try:
            seen |= os.sched_getaffinity(tid)
        except OSError:
            continue  # the thread ended while we read
    return sorted(seen) if seen else None
