"""The simulator's control-period stepping, as the simulator node runs it (no ROS).

One implementation of what the node does each control period, for the node and for the
in-process engine: the state at t_k is read (ground truth, then the measurement, which draws
the sensor noise from the seeded generator), the command for t_k is applied, the physics
advances one period, and the touchdowns of that period are reported. The node publishes what
a step returns; the engine hands it to the flight software's cores directly. An optional
transport delay of n control periods applies each command n periods after it came (the
first n periods fly the initial rotor speeds).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from birotor_sim.simulator import MotorFault, Simulator, State, Touchdown


@dataclass(frozen=True)
class StepOutput:
    """The state published at time_ns (the start, or the end of a period) [ns]."""

    step: int                           # control periods since the start
    time_ns: int
    truth: State
    measured: State                     # truth plus the sensor noise (Simulator.measure)
    touchdowns: tuple[Touchdown, ...]   # touchdowns during the period that ended here
    finished: bool                      # the end time is reached: the simulator holds


class ControlPeriodStepper:
    """Steps a Simulator one control period at a time, up to an optional end time."""

    def __init__(self, simulator: Simulator, period_s: float, end_time_s: float = 0.0,
                 command_delay_periods: int = 0) -> None:
        """period_s: control period [s], a whole number of physics steps; end_time_s: stop
        advancing there (0 = never); command_delay_periods: transport delay of the commands
        [periods], 0 = none."""
        if command_delay_periods < 0:
            raise ValueError(f'command_delay_periods must be >= 0, got {command_delay_periods}')
        self.simulator = simulator
        self._delayed = deque([simulator.rotor_command] * command_delay_periods)
        self._period_s = period_s
        self._period_ns = round(period_s * 1e9)
        self._end_ns = round(end_time_s * 1e9)
        self._step = 0

    @property
    def time_ns(self) -> int:
        """Sim time of the last step, ns."""
        return self._step * self._period_ns

    @property
    def finished(self) -> bool:
        """True once the configured duration is stepped."""
        return bool(self._end_ns) and self.time_ns >= self._end_ns

    def start(self) -> StepOutput:
        """The initial state (t = 0), measured once."""
        return self._output(())

    def set_command(self, speeds_rad_s: Sequence[float]) -> None:
        """The rotor command for the coming period (Simulator.set_rotor_command: ValueError
        on a bad one, the last valid command kept)."""
        if self._delayed:
            speeds = np.array(speeds_rad_s, dtype=float)  # kept now, applied when due
            self.simulator.set_rotor_command(self._delayed[0])
            self._delayed.popleft()
            self._delayed.append(speeds)
            return
        self.simulator.set_rotor_command(speeds_rad_s)

    def advance(self) -> StepOutput:
        """Advance one control period with the current command; the state at its end."""
        touchdowns = self.simulator.advance(self._period_s)
        self._step += 1
        return self._output(tuple(touchdowns))

    def hold(self) -> StepOutput:
        """Let one control period pass with the vehicle held still (Simulator.hold)."""
        self.simulator.hold(self._period_s)
        self._step += 1
        return self._output(())

    def add_fault(self, motor: int, effectiveness: float, onset_s: float) -> MotorFault:
        """Schedule a motor fault; an onset already past acts from now (ValueError on a bad
        fault). The fault as scheduled."""
        fault = MotorFault(motor=int(motor), effectiveness=float(effectiveness),
                           onset_time_s=max(onset_s, self.simulator.time_s))
        self.simulator.add_fault(fault)
        return fault

    def _output(self, touchdowns: tuple[Touchdown, ...]) -> StepOutput:
        truth = self.simulator.truth()
        measured = self.simulator.measure()
        return StepOutput(self._step, self.time_ns, truth, measured, touchdowns,
                          self.finished)
