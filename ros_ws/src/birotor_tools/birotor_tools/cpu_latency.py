"""A CPU wake-up latency request (Linux PM QoS) held while a lock-step run lasts. Plain Python.

Why: in lock-step every step is a chain of wake-ups (the simulator publishes, the controller
wakes, computes and publishes, the simulator wakes and steps), and between them a CPU often
has nothing to do for a few tens of microseconds. An idle CPU enters an idle state, and
leaving it is part of the next wake-up. On the project's machine (a Firecracker VM, cpuidle
driver haltpoll with ``guest_halt_poll_ns=0``) idle means HLT: every wake-up of an idle
virtual CPU is an exit to the host and an interrupt back.

The kernel's CPU latency QoS interface, ``/dev/cpu_dma_latency``, lets a process ask that
no CPU take longer than N us to wake up; the request lasts while the file is open. With 0 us
the idle CPUs poll instead of halting. This is what cyclictest and real-time robot set-ups
hold (it is the same as the ``idle=poll`` boot option, but only for as long as the run).
The file closes with the process, so the request ends with the launcher even if it is
killed.

Measured (docs/performance.md): stepping 7 % faster with one process per node, 7-15 %
composed, the flights identical to the digit. It changes a machine-wide power setting and
costs power (the idle CPUs spin for the run), so it is opt-in: the 'none' policy (the
default) never touches the device, and 'hold' holds the request only in lock-step (a
real-time run waits on the wall clock, not on wake-ups, and would spin the CPUs for its whole
duration) and only where the device is writable (root); otherwise the run goes on without it
and says why.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import BinaryIO

DEVICE = Path('/dev/cpu_dma_latency')
#: 'none' (the default): never asked; 'hold': held in lock-step where the device is writable.
POLICIES = ('none', 'hold')
DEFAULT_POLICY = 'none'


@dataclass
class LatencyRequest:
    """What was asked of the kernel for this run, and why (for the log and summary.json)."""

    policy: str
    held: bool
    reason: str
    latency_us: int | None = None
    _file: BinaryIO | None = field(default=None, repr=False)

    def release(self) -> None:
        """End the request (closing the device file is what ends it); idempotent."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def as_dict(self) -> dict:
        """The request as summary.json records it."""
        return {'policy': self.policy, 'held': self.held, 'latency_us': self.latency_us,
                'reason': self.reason}


def request_cpu_latency(policy: str, lockstep: bool, device: Path = DEVICE,
                        latency_us: int = 0) -> LatencyRequest:
    """Hold a ``latency_us`` CPU wake-up latency request on ``device`` if ``policy`` says so.

    Never raises for a device that is missing or not writable: the run is only slower
    without the request, so the reason is returned instead.
    """
    if policy not in POLICIES:
        raise ValueError(f'cpu latency policy must be one of {POLICIES}, got {policy!r}')
    if not 0 <= latency_us < 2 ** 31:
        raise ValueError(f'latency_us must be in [0, 2^31), got {latency_us}')
    if policy == 'none':
        return LatencyRequest(policy, False, 'not requested (--cpu-latency none, the default; '
                              'hold asks for it)')
    if not lockstep:
        return LatencyRequest(policy, False, 'real time: a run paced by the wall clock gains '
                              'nothing and would keep the idle CPUs spinning')
    try:
        handle = open(device, 'wb', buffering=0)  # noqa: SIM115 - held open for the run
    except OSError as error:
        return LatencyRequest(policy, False, f'{device} not available ({_why(error)}): idle '
                              'CPUs keep their own wake-up latency')
    try:
        handle.write(struct.pack('=i', latency_us))  # the binary form: a native s32
    except OSError as error:
        handle.close()
        return LatencyRequest(policy, False, f'{device} refused the request ({_why(error)}): '
                              'idle CPUs keep their own wake-up latency')
    return LatencyRequest(policy, True, f'{latency_us} us held on {device} while the run '
                          'lasts (idle CPUs poll)', latency_us, handle)


def _why(error: OSError) -> str:
    return error.strerror or str(error)
