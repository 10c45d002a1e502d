"""The in-process engine: a scenario flown by the flight software's own cores, without DDS.

``run_scenario(scenario) -> EngineRun`` builds every node's core from the parameters the
launcher gives that node (``Scenario.node_parameters`` and the vehicle file, resolved with the
node's own table and builders) and steps them in the order and with the timing of the
lock-step graph, one control period T at a time:

1. the simulator's state at t_k (ground truth, then the measurement with its noise draws) is
   read by the flight software as the graph's Odometry carries it (birotor_msgs_py.samples:
   velocity through base_link, quaternion renormalised); touchdowns of the period that ended
   at t_k reach the mode manager first;
2. the planner keeps the odometry; the mode manager steps t_k + lookahead T (on the first
   odometry every stamp from t_k on), its faults go to the simulator, and the planner answers
   each heartbeat with its setpoint (planning a landing from the odometry the switch was
   decided on);
3. the controller steps t_k with that odometry and the setpoint and mode stamped t_k;
4. the simulator applies the command and advances one period.

The run ends where the launcher ends it: 1 s of sim time after the first DISARMED heartbeat,
or at the scenario's duration. Its histories are the messages the recorder would have kept
(ground-truth odometry, controller/state, setpoints, heartbeats with their transition
stamps, the planned path, the first touchdown and fault), turned into a ``metrics.RunData``
by the same function that reads a bag, so the summary is ``metrics.compute_summary`` of the
same numbers. A run is always lock-step (a scenario's `lockstep: false` paces the graph in
real time, which the engine has no use for). Nothing here imports rclpy or a message
package.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path
import time
from typing import Any

import numpy as np

from birotor_control.controller_core import (
    ControllerCore,
    StepInputs,
    controller_state_numbers,
)
from birotor_control.controller_parameters import PARAMETERS as CONTROLLER_PARAMETERS
from birotor_control.controller_parameters import supervisor_from_parameters
from birotor_control.failure_detector import DetectorStatus
from birotor_control.mode_heartbeat import Heartbeat, HeartbeatSchedule, invalid_odometry
from birotor_control.mode_manager import FlightModeId, ModeManager, RotorCommandSample
from birotor_control.mode_manager_parameters import PARAMETERS as MODE_MANAGER_PARAMETERS
from birotor_control.mode_manager_parameters import config_from_parameters
from birotor_control.supervisor import InputStatus, StepResult
from birotor_msgs_py.samples import (
    WORLD_FRAME,
    FlightModeSample,
    InvalidMessageError,
    OdometrySample,
    SetpointSample,
    odometry_body_velocity,
    odometry_sample_from_fields,
    setpoint_sample_from_fields,
)
from birotor_node_kit.parameters import ParameterError, resolve_parameters
from birotor_planner.planner_core import PlannerCore, PlannerReaction
from birotor_planner.planner_parameters import PARAMETERS as PLANNER_PARAMETERS
from birotor_planner.planner_parameters import planner_setup_from_parameters
from birotor_sim.sim_parameters import PARAMETERS as SIMULATOR_PARAMETERS
from birotor_sim.sim_parameters import simulation_from_parameters
from birotor_sim.simulator import Simulator, State, Touchdown
from birotor_sim.stepping import ControlPeriodStepper, StepOutput
from birotor_tools import metrics
from birotor_tools.scenario import Scenario, resolve_hover, vehicle_parameters

#: Each node's parameter table, by the launcher's node name.
TABLES = {'simulator': SIMULATOR_PARAMETERS, 'mode_manager': MODE_MANAGER_PARAMETERS,
          'planner': PLANNER_PARAMETERS, 'controller': CONTROLLER_PARAMETERS}
#: The nodes that get the vehicle file besides their own parameters (as the launcher does).
VEHICLE_NODES = ('simulator', 'controller', 'mode_manager')
#: The launcher ends a run this long after the first DISARMED heartbeat [ns].
END_AFTER_DISARMED_NS = 1_000_000_000


class EngineError(RuntimeError):
    """The run could not be carried out (where the graph would stop: a refused command)."""


@dataclass
class EngineRun:
    """One scenario flown in-process: its summary (metrics.compute_summary plus the verdict),
    the run's data when asked for, the wall time [s] of the flight (the cores' set-up
    excluded), its sim time [s] and this process's CPU time [s] for the flight.

    trace (with the run data): what no topic of the bag carries, per published state:
    't' [s], the ground truth 'angular_velocity_rad_s' (N, 3, base_link FLU) and applied
    'rotor_speeds_rad_s' (N, 4); per controller step 'compute_s'; and 'law_refusals', the
    (t [s], reason) of every step whose state the law refused (the controller then holds).
    """

    summary: dict
    run_data: metrics.RunData | None
    wall_time_s: float
    sim_time_s: float
    trace: dict | None = None
    cpu_time_s: float = 0.0


def node_values(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Every node's resolved parameters: what it would read from the launcher's parameters
    files (its own, after the vehicle file's `vehicle.*` entries it declares)."""
    resolve_hover(scenario)
    vehicle = {f'vehicle.{key}': value
               for key, value in vehicle_parameters(scenario.vehicle_file).items()}
    values = {}
    for node, table in TABLES.items():
        given = dict(scenario.node_parameters[node])
        if node in VEHICLE_NODES:
            names = {spec.name for spec in table}
            given = {**{k: v for k, v in vehicle.items() if k in names}, **given}
        try:
            values[node] = resolve_parameters(table, given)
        except ParameterError as error:
            raise ParameterError(f'{node}: {error}') from None
    return values


class _Recorder:
    """The messages a recorder would keep of a run, as metrics.run_data_from_records takes
    them, for the topics the scenario records."""

    def __init__(self, topics: tuple[str, ...], trace: bool) -> None:
        self.ctrl, self.odom, self.setp = metrics.empty_records()
        self.detector = metrics.empty_detector_records()
        self.trace: dict[str, list] | None = {
            't': [], 'angular_velocity_rad_s': [], 'rotor_speeds_rad_s': [], 'compute_s': [],
            'law_refusals': []} if trace else None
        self.path: list | None = None
        self.modes_raw: list[tuple[int, int, int, str, int]] = []
        self.touchdown: dict | None = None
        self.fault: dict | None = None
        self.counts: dict[str, int] = {}
        self.topics = set(topics)
        self.truth = not topics or metrics.TOPIC_ODOM_TRUTH in topics

    def wants(self, topic: str) -> bool:
        return not self.topics or topic in self.topics

    def run_data(self) -> metrics.RunData:
        self.counts = {metrics.TOPIC_CONTROLLER: len(self.ctrl['t']),
                       (metrics.TOPIC_ODOM_TRUTH if self.truth else metrics.TOPIC_ODOM):
                       len(self.odom['t']), metrics.TOPIC_SETPOINT: len(self.setp['t']),
                       metrics.TOPIC_MODE: len(self.modes_raw)}
        keep = {name: self.wants(topic) for name, topic in (
            ('ctrl', metrics.TOPIC_CONTROLLER), ('setp', metrics.TOPIC_SETPOINT),
            ('modes', metrics.TOPIC_MODE), ('path', metrics.TOPIC_PATH),
            ('touchdown', metrics.TOPIC_TOUCHDOWN), ('fault', metrics.TOPIC_FAULT))}
        empty_ctrl, empty_odom, empty_setp = metrics.empty_records()
        odom_topic = metrics.TOPIC_ODOM_TRUTH if self.truth else metrics.TOPIC_ODOM
        odom = self.odom if self.truth or self.wants(metrics.TOPIC_ODOM) else empty_odom
        return metrics.run_data_from_records(
            '', self.ctrl if keep['ctrl'] else empty_ctrl, odom, odom_topic,
            self.setp if keep['setp'] else empty_setp, self.path if keep['path'] else None,
            self.modes_raw if keep['modes'] else [],
            dict(self.touchdown) if keep['touchdown'] and self.touchdown else None,
            dict(self.fault) if keep['fault'] and self.fault else None, self.counts,
            detector=self.detector if self.wants(metrics.TOPIC_DETECTOR) else None)


class _Run:
    """One scenario's cores and the lock-step order between them (module docstring)."""

    def __init__(self, scenario: Scenario, trace: bool = False) -> None:
        values = node_values(scenario)
        sim = values['simulator']
        setup = simulation_from_parameters(sim)
        self.stepper = ControlPeriodStepper(
            Simulator(setup.vehicle, setup.config, setup.initial), setup.period_s,
            sim['end_time_s'], sim['command_delay_periods'])
        mode_manager = values['mode_manager']
        config = config_from_parameters(mode_manager)
        self.heartbeats = HeartbeatSchedule(ModeManager(config), config.control_period_s,
                                            mode_manager['lookahead_periods'])
        self.planner = PlannerCore(planner_setup_from_parameters(values['planner']))
        self.yaw_rad = self.planner.setup.yaw_rad
        controller = values['controller']
        # The emergency law of a motor is built at its first switch (the node builds all four
        # up front, for the real-time loop): the same law, and a flight without that failure
        # does not pay for its Riccati equation.
        _model, supervisor = supervisor_from_parameters(controller, prebuild_laws=False)
        self.controller = ControllerCore(supervisor, controller['control_period_s'],
                                         controller['max_position_jump_m'])
        self.setpoints: StepInputs[SetpointSample] = StepInputs(controller['control_period_s'])
        self.modes: StepInputs[FlightModeSample] = StepInputs(controller['control_period_s'])
        self.annunciated = config.faults_annunciated
        # the command of the last controller step, stamped: the failure detector's input
        # with the next odometry (controller/state in the graph)
        self.last_command: RotorCommandSample | None = None
        self.disarmed_ns: int | None = None
        self.record = _Recorder(scenario.record_topics, trace)
        self.record.path = self.planner.path()[2].tolist()

    # ---- one control period ---------------------------------------------------------------
    def period(self, output: StepOutput) -> None:
        """The flight software's work on the state published at output.time_ns."""
        stamp_ns = output.time_ns
        self._record_state(output)
        for touchdown in output.touchdowns:
            self._record_touchdown(touchdown)
            # as the node has it: the Touchdown message's stamp, whole nanoseconds
            self.heartbeats.report_touchdown(round(touchdown.time_s * 1e9))
        sample = _read_odometry(stamp_ns, output.measured)
        self._react(self.planner.add_odometry(stamp_ns, sample))
        odometry = invalid_odometry(stamp_ns) if sample is None else sample
        beats, _skipped = self.heartbeats.on_odometry(stamp_ns, odometry, self.last_command)
        for beat in beats:
            self._heartbeat(beat)
        if beats and beats[-1].status.detector is not None:
            self._record_detector(stamp_ns, beats[-1].status.detector)
        self._control(stamp_ns, sample)

    def _heartbeat(self, beat: Heartbeat) -> None:
        status = beat.status
        for fault in status.faults_to_inject:
            # the onset as MotorFault carries it: builtin_interfaces/Time, whole nanoseconds
            onset_ns = round(fault.onset_time_s * 1e9)
            self.stepper.add_fault(fault.motor, fault.effectiveness, onset_ns * 1e-9)
            if self.record.fault is None:
                self.record.fault = {'t_ns': onset_ns if onset_ns > 0 else beat.stamp_ns,
                                     'motor': int(fault.motor),
                                     'effectiveness': float(fault.effectiveness)}
        mode = int(status.mode)
        self.modes.add(beat.stamp_ns, FlightModeSample(beat.stamp_ns, mode,
                                                       int(status.failed_motor),
                                                       status.motors_off))
        self.record.modes_raw.append((beat.stamp_ns, mode, int(status.reason),
                                      str(status.detail), beat.transition_ns or 0))
        if mode == FlightModeId.DISARMED and self.disarmed_ns is None:
            self.disarmed_ns = beat.stamp_ns
        self._react(self.planner.on_heartbeat(beat.stamp_ns, mode))

    def _react(self, reaction: PlannerReaction) -> None:
        if reaction.landing is not None:
            _start, _times, positions = self.planner.path()
            self.record.path = positions.tolist()
        for stamp_ns in reaction.setpoint_stamps_ns:
            scheduled = self.planner.setpoint(stamp_ns)
            p = scheduled.point
            vectors = [p.position.tolist(), p.velocity.tolist(), p.acceleration.tolist(),
                       p.jerk.tolist(), p.snap.tolist()]
            try:
                setpoint = setpoint_sample_from_fields(
                    stamp_ns, WORLD_FRAME, vectors, float(self.yaw_rad), int(scheduled.phase),
                    int(scheduled.plan_id))
            except InvalidMessageError:
                continue  # the controller rejects it (and holds or uses the latest)
            self.setpoints.add(stamp_ns, setpoint)
            setp = self.record.setp
            setp['t'].append(stamp_ns)
            setp['position'].append(vectors[0])
            setp['phase'].append(int(scheduled.phase))
            setp['plan_id'].append(int(scheduled.plan_id))

    def _control(self, stamp_ns: int, sample: OdometrySample | None) -> None:
        status = InputStatus.OK
        if sample is None:
            status = InputStatus.ODOMETRY_INVALID
        elif self.controller.check_odometry(sample) is not None:
            sample, status = None, InputStatus.ODOMETRY_INVALID
        step = self.controller.step(stamp_ns, sample, self.setpoints.latest(stamp_ns),
                                    self.modes.latest(stamp_ns), status)
        self._record_controller(stamp_ns, step.result)
        trace = self.record.trace
        if trace is not None:
            trace['compute_s'].append(step.compute_s)
            if step.refusal is not None:
                trace['law_refusals'].append((stamp_ns * 1e-9, step.refusal))
        self.last_command = RotorCommandSample(
            stamp_ns * 1e-9, tuple(step.result.rotor_speeds_rad_s.tolist()))
        try:
            self.stepper.set_command(step.result.rotor_speeds_rad_s)
        except ValueError as error:
            raise EngineError(f'the simulator refused the command for t = '
                              f'{stamp_ns * 1e-9:.3f} s ({error}): in lock-step the graph '
                              'stops here') from None

    # ---- the recorder's view --------------------------------------------------------------
    def _record_state(self, output: StepOutput) -> None:
        state = output.truth if self.record.truth else output.measured
        odom = self.record.odom
        odom['t'].append(output.time_ns)
        odom['position'].append(state.position_m.tolist())
        w, x, y, z = state.orientation_wxyz.tolist()
        odom['quaternion'].append([x, y, z, w])
        trace = self.record.trace
        if trace is not None:
            trace['t'].append(output.time_ns * 1e-9)
            trace['angular_velocity_rad_s'].append(output.truth.angular_velocity_rad_s)
            trace['rotor_speeds_rad_s'].append(output.truth.rotor_speeds_rad_s)

    def _record_detector(self, stamp_ns: int, status: DetectorStatus) -> None:
        """failure_detector/state as the recorder keeps it (metrics' detector records)."""
        det = self.record.detector
        det['t'].append(stamp_ns)
        det['decision'].append(int(status.decision))
        det['cause'].append(int(status.cause))
        det['motor'].append(int(status.motor))
        det['candidate_motor'].append(int(status.candidate_motor))
        det['acting'].append(not self.annunciated)
        det['effectiveness'].append(float(status.effectiveness))
        when = status.decision_time_s
        det['decision_t'].append(round(when * 1e9) if math.isfinite(when) else 0)
        det['residual'].append(list(status.residual))  # tuples of floats
        det['loss_estimate'].append(list(status.loss_estimate))
        det['score'].append(list(status.score))

    def _record_touchdown(self, touchdown: Touchdown) -> None:
        if self.record.touchdown is None:
            self.record.touchdown = {
                't_ns': round(touchdown.time_s * 1e9),
                'position': [float(v) for v in touchdown.position_m],
                'vertical_speed': float(touchdown.vertical_speed_mps),
                'horizontal_speed': float(touchdown.horizontal_speed_mps),
                'tilt': float(touchdown.tilt_rad), 'spin_rate': float(touchdown.spin_rate_rad_s)}

    def _record_controller(self, stamp_ns: int, result: StepResult) -> None:
        numbers = controller_state_numbers(result)
        ctrl = self.record.ctrl
        ctrl['t'].append(stamp_ns)
        for key in metrics.CONTROLLER_FIELDS:
            ctrl[key].append(getattr(numbers, key))
        ctrl['rotor_speed_command'].append(numbers.rotor_speed_command)
        ctrl['any_saturated'].append(any(numbers.saturated))
        ctrl['law'].append(numbers.law)
        ctrl['controlled_axis'].append(numbers.controlled_axis)
        ctrl['position_error'].append(numbers.position_error)

    def ended(self, output: StepOutput) -> bool:
        """Where the launcher ends the run: at the duration, or 1 s after DISARMED."""
        return output.finished or (self.disarmed_ns is not None and output.time_ns
                                   >= self.disarmed_ns + END_AFTER_DISARMED_NS)


def _read_odometry(stamp_ns: int, measured: State) -> OdometrySample | None:
    """The flight software's sample of the measured state as Odometry carries it; None for one
    it would reject (non-finite values)."""
    q = measured.orientation_wxyz.tolist()
    try:
        return odometry_sample_from_fields(
            stamp_ns, measured.position_m.tolist(), q,
            odometry_body_velocity(q, measured.velocity_mps.tolist()),
            measured.angular_velocity_rad_s.tolist())
    except InvalidMessageError:
        return None


def run_scenario(scenario: Scenario, *, keep_run_data: bool = False) -> EngineRun:
    """Fly one scenario in-process (module docstring); ParameterError names a bad node
    parameter, EngineError says where the graph would have stopped."""
    run = _Run(scenario, trace=keep_run_data)
    started, cpu_started = time.perf_counter(), time.process_time()
    output = run.stepper.start()
    while True:
        run.period(output)
        if run.ended(output):
            break
        output = run.stepper.advance()
    wall_s, cpu_s = time.perf_counter() - started, time.process_time() - cpu_started
    data = run.record.run_data()
    summary = metrics.compute_summary(data)
    summary['landed_within_tolerance'] = metrics.landed_within_tolerance(
        summary, scenario.landing_tolerance_m, scenario.max_touchdown_speed_mps)
    sim_s = output.time_ns * 1e-9
    summary.update({'scenario': scenario.name, 'engine': 'in_process',
                    'landing_tolerance_m': scenario.landing_tolerance_m,
                    'wall_time_s': round(wall_s, 3),
                    'real_time_factor': round(sim_s / wall_s, 3) if wall_s > 0 else None})
    trace = None
    if run.record.trace is not None:
        trace = {key: value if key == 'law_refusals' else np.asarray(value)
                 for key, value in run.record.trace.items()}
    return EngineRun(summary, data if keep_run_data else None, wall_s, sim_s, trace, cpu_s)


def run_and_write(scenario: Scenario, bags_dir: Path, make_report: bool) -> int:
    """The launcher's --in-process: fly, write <bags>/<scenario>-<time>/summary.json (and the
    report), print the verdict; the exit code is the launcher's (0 landed within tolerance,
    1 not, 2 the run could not be carried out)."""
    try:
        result = run_scenario(scenario, keep_run_data=make_report)
    except (ParameterError, EngineError) as error:
        print(f'launcher: FAILED (in-process): {error}')
        return 2
    from birotor_tools.run_summary import SUMMARY_KEYS, print_summary, print_verdict, run_dir_name
    run_dir = run_dir_name(bags_dir, scenario.name, 'in-process')
    run_dir.mkdir(parents=True)
    summary = result.summary
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2, sort_keys=True) + '\n')
    print(f"launcher: scenario '{scenario.name}' flown in-process (no DDS): "
          f'{result.sim_time_s:.2f} s of sim time in {result.wall_time_s:.2f} s '
          f'({summary["real_time_factor"]}x real time)')
    if make_report:
        from birotor_tools import report
        report.write_report(result.run_data, str(run_dir / 'report'), scenario.name)
        print(f'launcher: report  {run_dir / "report"}')
    print(f'launcher: summary {run_dir / "summary.json"}')
    print_summary(summary, SUMMARY_KEYS)
    return print_verdict(summary, scenario.landing_tolerance_m)
