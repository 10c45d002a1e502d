"""Run metrics from a recorded bag (plain Python + numpy, no rclpy).

``load_run(bag_dir) -> RunData`` decodes the topics the report and the scenario launcher need
(with the bag's own schemas, mcap_ros2's decoder); ``compute_summary(run) -> dict`` computes:

=========================== ===============================================================
key                         meaning
=========================== ===============================================================
landed                      touchdown reported, or flight mode LANDED/DISARMED reached
landing_error_m             horizontal (xy, odom) distance touchdown position -> final
                            setpoint (last trajectory/setpoint, else last trajectory/path pose)
landing_error_3d_m          the same in 3D
touchdown_speed_mps         |v| at impact (sqrt(vertical^2 + horizontal^2)) from `touchdown`
touchdown_vertical_speed_mps, touchdown_horizontal_speed_mps, touchdown_tilt_deg
max_tilt_deg                max angle between body z and world z (odometry/ground_truth)
                            from the start to touchdown
min_altitude_m              lowest odom z of odometry/ground_truth from the start to
                            touchdown (the touchdown height when it touched down)
max_abs_roll_deg            max |roll| of controller/state (paper convention) in the window
rms_tracking_error_m        RMS of controller/state.position_error_norm in the window
max_tracking_error_m        max of the same
tracking_window             'emergency_landing' (flight mode EMERGENCY_LANDING), else 'all'
                            (from the start); either way it ends at touchdown
rms_hold_error_m            RMS/max position error while the latest setpoint's phase is
max_hold_error_m            PHASE_HOLD and a law is active (None if there is no hold)
saturation_fraction         fraction of controller/state samples with any_saturated (window)
sim_time_s                  span of the recorded (sim) time
fault_time_s, detection_time_s, landing_time_s  (relative to the start; None if unknown)
                            the fault is the earliest of the first announced one
                            (fault/injected) and the first propeller a motor_failure trigger
                            broke (fault/triggered)
final_mode                  name of the last flight mode
detection_latency_s         the failure detector's first decision (the odometry time it
                            decided on) minus the fault's onset (None: no decision or fault)
detected_motor              the motor of that decision (None: none)
detector_decision           FAILURE or PARTIAL_LOSS (None: no decision)
detector_acting             True when the detector's decision drove the mode switch (fault
                            not announced), False when it only monitored
switch_latency_s            the first mode change away from NOMINAL minus the onset: the
                            decision plus the mode manager's lookahead
false_alarms                detector decisions with no fault before them or naming another
                            motor than the fault's (None without the detector's topic)
detector_max_score          the largest per-motor score of the detector while it ran
                            (HEALTHY or SUSPECT) before the fault's onset, the whole run
                            without a fault: its margin to the flag threshold (the
                            detector's threshold_sigma, 5 by default) in
                            fault-free flight (None: never ran)
mode_transitions            [{t, mode, reason, detail}]
=========================== ===============================================================

Times are the messages' header stamps (sim time in simulation), else their log times,
relative to ``RunData.t0_ns`` (the earliest of them); a flight-mode transition is placed at
the heartbeat's ``transition_stamp`` when it has one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from birotor_control.failure_detector import Decision
from birotor_control.mode_manager import FlightModeId, TransitionReason
from birotor_msgs_py import topic_names
from birotor_msgs_py.topic_names import absolute
from birotor_planner.schedule import Phase
from birotor_tools.bag_reader import BagReader

# The recorded topics (absolute names, as a bag has them) and the detector's decisions
TOPIC_CONTROLLER = absolute(topic_names.CONTROLLER_STATE)
TOPIC_ODOM_TRUTH = absolute(topic_names.ODOMETRY_GROUND_TRUTH)
TOPIC_ODOM = absolute(topic_names.ODOMETRY)
TOPIC_SETPOINT = absolute(topic_names.TRAJECTORY_SETPOINT)
TOPIC_PATH = absolute(topic_names.TRAJECTORY_PATH)
TOPIC_MODE = absolute(topic_names.FLIGHT_MODE)
TOPIC_TOUCHDOWN = absolute(topic_names.TOUCHDOWN)
TOPIC_FAULT = absolute(topic_names.FAULT_INJECTED)
TOPIC_FAULT_TRIGGERED = absolute(topic_names.FAULT_TRIGGERED)
TOPIC_DETECTOR = absolute(topic_names.FAILURE_DETECTOR_STATE)
DECISION_HEALTHY = int(Decision.HEALTHY)
DECISION_SUSPECT = int(Decision.SUSPECT)
DECISION_PARTIAL_LOSS = int(Decision.PARTIAL_LOSS)
DECISION_FAILURE = int(Decision.FAILURE)
DECISION_NAMES = {int(d): d.name for d in Decision}

MODE_NAMES = {int(m): m.name for m in FlightModeId}
MODE_EMERGENCY_LANDING = int(FlightModeId.EMERGENCY_LANDING)
MODE_LANDED = int(FlightModeId.LANDED)
MODE_DISARMED = int(FlightModeId.DISARMED)
PHASE_HOLD = int(Phase.HOLD)
REASON_NAMES = {int(r): r.name for r in TransitionReason}


def _empty(*shape: int) -> np.ndarray:
    return np.zeros((0,) + shape)


@dataclass
class RunData:
    """Decoded arrays of one run; times in seconds from ``t0_ns``."""

    bag: str = ''
    t0_ns: int = 0
    controller: dict = field(default_factory=dict)  # t, position_error_norm, ... (arrays)
    odom: dict = field(default_factory=dict)        # t, position (N,3), quaternion (N,4)
    odom_topic: str = ''
    setpoint: dict = field(default_factory=dict)    # t, position (N,3), phase
    path: np.ndarray = field(default_factory=lambda: _empty(3))  # planned path (M,3)
    modes: list = field(default_factory=list)       # transitions: (t, mode, reason, detail)
    touchdown: dict | None = None
    fault: dict | None = None
    detector: dict = field(default_factory=dict)    # t, decision, motor, residual (N,4), ...
    topic_counts: dict = field(default_factory=dict)
    truncated: bool = False

    def has(self, name: str) -> bool:
        """True if the run has samples of the named source (odometry, controller, ...)."""
        d = getattr(self, name)
        return bool(d) and len(d.get('t', ())) > 0


def _stamp_ns(msg: Any, log_time: int) -> int:
    header = getattr(msg, 'header', None)
    if header is not None:
        ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        if ns > 0:
            return ns
    return int(log_time)


# Stamps below this are sim time (the graph's clock starts at 0), above it wall time.
_SIM_TIME_LIMIT_NS = 10 * 365 * 86400 * 1_000_000_000


def _time_ns(t: Any) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def load_run(bag_dir: str) -> RunData:
    """Decode a recorded run (raises bag_reader.BagError for an unreadable bag)."""
    reader = BagReader(bag_dir)
    topics = reader.topics()
    odom_topic = TOPIC_ODOM_TRUTH if TOPIC_ODOM_TRUTH in topics else TOPIC_ODOM
    wanted = [TOPIC_CONTROLLER, odom_topic, TOPIC_SETPOINT, TOPIC_PATH, TOPIC_MODE,
              TOPIC_TOUCHDOWN, TOPIC_FAULT, TOPIC_FAULT_TRIGGERED, TOPIC_DETECTOR]
    ctrl, odom, setp = empty_records()
    det = empty_detector_records()
    path = None
    modes_raw: list[tuple[int, int, int, str]] = []
    touchdown = None
    # the first announced fault, the first propeller a trigger broke: the earlier is the fault
    faults: dict[str, dict | None] = {TOPIC_FAULT: None, TOPIC_FAULT_TRIGGERED: None}
    for topic, _type, log_time, msg in reader.iter_messages(
            [t for t in wanted if t in topics]):
        t = _stamp_ns(msg, log_time)
        if topic == TOPIC_CONTROLLER:
            ctrl['t'].append(t)
            for k in CONTROLLER_FIELDS:
                ctrl[k].append(float(getattr(msg, k)))
            ctrl['rotor_speed_command'].append([float(v) for v in msg.rotor_speed_command])
            ctrl['any_saturated'].append(bool(msg.any_saturated))
            ctrl['law'].append(int(msg.law))
            ctrl['controlled_axis'].append(int(msg.controlled_axis))
            e = msg.position_error
            ctrl['position_error'].append([e.x, e.y, e.z])
        elif topic == odom_topic:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            odom['t'].append(t)
            odom['position'].append([p.x, p.y, p.z])
            odom['quaternion'].append([q.x, q.y, q.z, q.w])
        elif topic == TOPIC_SETPOINT:
            p = msg.position
            setp['t'].append(t)
            setp['position'].append([p.x, p.y, p.z])
            setp['phase'].append(int(msg.phase))
            setp['plan_id'].append(int(msg.plan_id))
        elif topic == TOPIC_PATH:
            path = [[ps.pose.position.x, ps.pose.position.y, ps.pose.position.z]
                    for ps in msg.poses]
        elif topic == TOPIC_MODE:
            modes_raw.append((t, int(msg.mode), int(msg.reason), str(msg.detail),
                              _time_ns(msg.transition_stamp)))
        elif topic == TOPIC_TOUCHDOWN and touchdown is None:
            p = msg.position
            touchdown = {'t_ns': t, 'position': [p.x, p.y, p.z],
                         'vertical_speed': float(msg.vertical_speed),
                         'horizontal_speed': float(msg.horizontal_speed),
                         'tilt': float(msg.tilt), 'spin_rate': float(msg.spin_rate)}
        elif topic == TOPIC_DETECTOR:
            det['t'].append(t)
            for k in ('decision', 'cause', 'motor', 'candidate_motor'):
                det[k].append(int(getattr(msg, k)))
            det['acting'].append(bool(msg.acting))
            det['effectiveness'].append(float(msg.effectiveness))
            det['decision_t'].append(_time_ns(msg.decision_stamp))
            for k in ('residual', 'loss_estimate', 'score'):
                det[k].append([float(v) for v in getattr(msg, k)])
        elif topic in faults and faults[topic] is None and (
                topic == TOPIC_FAULT or float(msg.effectiveness) < 1.0):
            onset = _time_ns(msg.onset)
            faults[topic] = {'t_ns': onset if onset > 0 else t, 'motor': int(msg.motor),
                             'effectiveness': float(msg.effectiveness)}
    known = [f for f in faults.values() if f is not None]
    fault = min(known, key=lambda f: f['t_ns']) if known else None

    return run_data_from_records(
        str(bag_dir), ctrl, odom, odom_topic, setp, path, modes_raw, touchdown, fault,
        {k: v.message_count for k, v in topics.items()}, reader.truncated, detector=det)


#: The controller/state fields a run keeps (RunData.controller's keys besides 't').
CONTROLLER_FIELDS = ('position_error_norm', 'angle_error', 'desired_angle', 'yaw_rate', 'roll',
                     'pitch', 'thrust', 'alpha', 'lyapunov_derivative')


def empty_records() -> tuple[dict[str, list], dict[str, list], dict[str, list]]:
    """The per-message lists run_data_from_records takes: controller/state, odometry and
    setpoint fields, each with 't' [ns]."""
    ctrl: dict[str, list] = {k: [] for k in (
        't', *CONTROLLER_FIELDS, 'rotor_speed_command', 'any_saturated', 'law',
        'controlled_axis', 'position_error')}
    odom: dict[str, list] = {'t': [], 'position': [], 'quaternion': []}
    setp: dict[str, list] = {'t': [], 'position': [], 'phase': [], 'plan_id': []}
    return ctrl, odom, setp


def empty_detector_records() -> dict[str, list]:
    """The failure_detector/state lists run_data_from_records takes ('t', 'decision_t' in ns;
    decision_t 0 before a decision)."""
    return {k: [] for k in ('t', 'decision', 'cause', 'acting', 'motor', 'effectiveness',
                            'decision_t', 'candidate_motor', 'residual', 'loss_estimate',
                            'score')}


def run_data_from_records(bag: str, ctrl: dict[str, list], odom: dict[str, list],
                          odom_topic: str, setp: dict[str, list], path: list | None,
                          modes_raw: list[tuple[int, int, int, str, int]],
                          touchdown: dict | None, fault: dict | None,
                          topic_counts: dict[str, int], truncated: bool = False,
                          detector: dict[str, list] | None = None) -> RunData:
    """A RunData from the messages of a run, however they were obtained (a bag, or the
    in-process engine's histories): times [ns] as stamped; modes_raw holds every heartbeat
    as (stamp, mode, reason, detail, transition stamp), touchdown and fault the first of
    each (with 't_ns'); detector the failure_detector/state records (or None)."""
    firsts = [min(v) for v in (ctrl['t'], odom['t'], setp['t'], [m[0] for m in modes_raw])
              if v]
    t0 = min(firsts) if firsts else 0
    if t0 < _SIM_TIME_LIMIT_NS:
        # Sim-time stamps: keep the simulator's own time axis (t = 0 at its start), so that
        # times do not depend on which message happened to be recorded first.
        t0 = 0

    def rel(values: list[int]) -> np.ndarray:
        return (np.asarray(values, dtype=np.int64) - t0) / 1e9 if values else np.zeros(0)

    run = RunData(bag=bag, t0_ns=t0, odom_topic=odom_topic, topic_counts=topic_counts,
                  truncated=truncated)
    if ctrl['t']:
        order = np.argsort(np.asarray(ctrl['t']), kind='stable')
        run.controller = {k: (rel(v) if k == 't' else np.asarray(v))[order]
                          for k, v in ctrl.items()}
    if odom['t']:
        order = np.argsort(np.asarray(odom['t']), kind='stable')
        run.odom = {k: (rel(v) if k == 't' else np.asarray(v, dtype=float))[order]
                    for k, v in odom.items()}
    if setp['t']:
        order = np.argsort(np.asarray(setp['t']), kind='stable')
        run.setpoint = {k: (rel(v) if k == 't' else np.asarray(v))[order]
                        for k, v in setp.items()}
    if path:
        run.path = np.asarray(path, dtype=float)
    det = detector
    if det and det['t']:
        order = np.argsort(np.asarray(det['t']), kind='stable')
        decided = np.asarray(det['decision_t'], dtype=np.int64)
        run.detector = {k: (rel(v) if k == 't' else np.asarray(v))[order]
                        for k, v in det.items() if k != 'decision_t'}
        run.detector['decision_t'] = np.where(decided > 0, (decided - t0) / 1e9, np.nan)[order]
    last_mode = None
    for t, mode, reason, detail, t_transition in sorted(modes_raw, key=lambda m: m[0]):
        if mode != last_mode:
            # the heartbeat carries the time of the transition; else the first heartbeat's
            # (the startup transition is stamped 0: the start of sim time)
            startup = last_mode is None and reason == 0
            when = t_transition if (t_transition > 0 or startup) and (
                last_mode is not None or startup) else t
            run.modes.append(((when - t0) / 1e9, mode, reason, detail))
            last_mode = mode
    if touchdown is not None:
        touchdown['t'] = (touchdown.pop('t_ns') - t0) / 1e9
        run.touchdown = touchdown
    if fault is not None:
        fault['t'] = (fault.pop('t_ns') - t0) / 1e9
        run.fault = fault
    return run


# ------------------------------------------------------------------------------------------
# Metrics
# ------------------------------------------------------------------------------------------

def mode_intervals(run: RunData, mode: int, t_end: float) -> list[tuple[float, float]]:
    """[start, end) intervals in which the flight mode was ``mode``."""
    out = []
    for i, (t, m, _r, _d) in enumerate(run.modes):
        if m == mode:
            end = run.modes[i + 1][0] if i + 1 < len(run.modes) else t_end
            out.append((t, end))
    return out


def _in_intervals(t: np.ndarray, intervals: list[tuple[float, float]]) -> np.ndarray:
    mask = np.zeros(t.shape, dtype=bool)
    for a, b in intervals:
        mask |= (t >= a) & (t < b)
    return mask


def tilt_rad(quaternion: np.ndarray) -> np.ndarray:
    """Angle between body z and world z for quaternions (x, y, z, w), shape (N, 4)."""
    q = np.asarray(quaternion, dtype=float)
    if q.size == 0:
        return np.zeros(0)
    n = np.linalg.norm(q, axis=1)
    n[n == 0] = 1.0
    x, y = q[:, 0] / n, q[:, 1] / n
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def _setpoint_phase_at(run: RunData, t: np.ndarray) -> np.ndarray:
    """Phase of the latest setpoint at each time (-1 before the first one)."""
    if not run.has('setpoint'):
        return np.full(t.shape, -1)
    st, phase = run.setpoint['t'], run.setpoint['phase']
    idx = np.searchsorted(st, t, side='right') - 1
    out = np.where(idx >= 0, phase[np.clip(idx, 0, len(phase) - 1)], -1)
    return out


def _tracking_error_from_odom(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """(t, |p_d - p|) from odometry and setpoints when controller/state is absent."""
    if not (run.has('odom') and run.has('setpoint')):
        return np.zeros(0), np.zeros(0)
    t = run.odom['t']
    idx = np.searchsorted(run.setpoint['t'], t, side='right') - 1
    ok = idx >= 0
    sp = run.setpoint['position'][np.clip(idx, 0, None)]
    err = np.linalg.norm(sp - run.odom['position'], axis=1)
    return t[ok], err[ok]


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else None


def _max(x: np.ndarray) -> float | None:
    return float(np.max(x)) if x.size else None


def _final_setpoint(run: RunData) -> np.ndarray | None:
    if run.has('setpoint'):
        return np.asarray(run.setpoint['position'][-1], dtype=float)
    if run.path.size:
        return np.asarray(run.path[-1], dtype=float)
    return None


def _span(run: RunData) -> tuple[float, float]:
    ends = [0.0]
    for d in (run.controller, run.odom, run.setpoint):
        if d and len(d.get('t', ())):
            ends.append(float(d['t'][-1]))
    ends += [m[0] for m in run.modes]
    if run.touchdown:
        ends.append(run.touchdown['t'])
    return 0.0, max(ends)


def compute_summary(run: RunData) -> dict:
    """The run's summary metrics (see the module docstring for the keys)."""
    _t_start, t_end = _span(run)
    modes_seen = {m for _t, m, _r, _d in run.modes}
    landed = run.touchdown is not None or bool(modes_seen & {MODE_LANDED, MODE_DISARMED})
    summary: dict = {
        'landed': bool(landed),
        'landing_error_m': None, 'landing_error_3d_m': None,
        'touchdown_speed_mps': None, 'touchdown_vertical_speed_mps': None,
        'touchdown_horizontal_speed_mps': None, 'touchdown_tilt_deg': None,
        'max_tilt_deg': None, 'max_abs_roll_deg': None, 'min_altitude_m': None,
        'rms_tracking_error_m': None, 'max_tracking_error_m': None, 'tracking_window': None,
        'rms_hold_error_m': None, 'max_hold_error_m': None,
        'saturation_fraction': None,
        'sim_time_s': float(t_end),
        'fault_time_s': run.fault['t'] if run.fault else None,
        'detection_time_s': None, 'landing_time_s': None,
        'final_mode': MODE_NAMES.get(run.modes[-1][1], str(run.modes[-1][1]))
        if run.modes else None,
        'mode_transitions': [
            {'t': round(t, 6), 'mode': MODE_NAMES.get(m, str(m)),
             'reason': REASON_NAMES.get(r, str(r)), 'detail': d}
            for t, m, r, d in run.modes],
        'controller_samples': int(len(run.controller.get('t', ()))),
        'truncated_bag': bool(run.truncated),
    }
    for t, m, _r, _d in run.modes:
        if m != 0 and summary['detection_time_s'] is None:
            summary['detection_time_s'] = float(t)
    summary.update(detector_summary(run))
    td = run.touchdown
    if td is not None:
        vz, vh = td['vertical_speed'], td['horizontal_speed']
        summary['touchdown_speed_mps'] = float(math.hypot(vz, vh))
        summary['touchdown_vertical_speed_mps'] = float(vz)
        summary['touchdown_horizontal_speed_mps'] = float(vh)
        summary['touchdown_tilt_deg'] = math.degrees(td['tilt'])
        summary['landing_time_s'] = float(td['t'])
        final = _final_setpoint(run)
        if final is not None:
            p = np.asarray(td['position'], dtype=float)
            summary['landing_error_m'] = float(np.linalg.norm(p[:2] - final[:2]))
            summary['landing_error_3d_m'] = float(np.linalg.norm(p - final))
    elif landed:
        landed_t = [t for t, m, _r, _d in run.modes if m in (MODE_LANDED, MODE_DISARMED)]
        summary['landing_time_s'] = float(landed_t[0]) if landed_t else None

    # The flight ends at touchdown: what comes after (on the ground, until the run is cut)
    # is not flight and would make the window statistics depend on where the run stops.
    t_stop = td['t'] if td is not None else t_end
    if run.has('odom'):
        mask = run.odom['t'] <= t_stop + 1e-9
        tilt = tilt_rad(run.odom['quaternion'][mask])
        summary['max_tilt_deg'] = math.degrees(float(np.max(tilt))) if tilt.size else None
        z = run.odom['position'][mask][:, 2] if tilt.size else np.empty(0)
        if td is not None:
            z = np.append(z, td['position'][2])
        summary['min_altitude_m'] = float(np.min(z)) if z.size else None

    emergency = mode_intervals(run, MODE_EMERGENCY_LANDING, t_end + 1e-9)
    if run.has('controller'):
        t = run.controller['t']
        err = run.controller['position_error_norm']
        flight = t <= t_stop + 1e-9
        window = flight & _in_intervals(t, emergency) if emergency else flight
        if emergency and not window.any():
            window = flight
            summary['tracking_window'] = 'all'
        else:
            summary['tracking_window'] = 'emergency_landing' if emergency else 'all'
        summary['rms_tracking_error_m'] = _rms(err[window])
        summary['max_tracking_error_m'] = _max(err[window])
        summary['saturation_fraction'] = (float(np.mean(run.controller['any_saturated'][window]))
                                          if window.any() else None)
        roll = np.abs(run.controller['roll'][window])
        summary['max_abs_roll_deg'] = math.degrees(float(np.max(roll))) if roll.size else None
        hold = (_setpoint_phase_at(run, t) == PHASE_HOLD) & (run.controller['law'] != 0)
        if hold.any():
            summary['rms_hold_error_m'] = _rms(err[hold])
            summary['max_hold_error_m'] = _max(err[hold])
    else:
        t, err = _tracking_error_from_odom(run)
        if t.size:
            flight = t <= t_stop + 1e-9
            window = flight & _in_intervals(t, emergency) if emergency else flight
            if not window.any():
                window = flight
            summary['tracking_window'] = ('emergency_landing' if emergency else 'all') + '_odom'
            summary['rms_tracking_error_m'] = _rms(err[window])
            summary['max_tracking_error_m'] = _max(err[window])
    return summary


def detector_summary(run: RunData) -> dict:
    """The failure detector's keys of the summary (see the module docstring)."""
    out: dict = {'detection_latency_s': None, 'detected_motor': None,
                 'detector_decision': None, 'detector_acting': None, 'switch_latency_s': None,
                 'false_alarms': None, 'detector_max_score': None}
    fault = run.fault
    switched = [t for t, m, _r, _d in run.modes if m != 0]
    if fault is not None and switched and switched[0] >= fault['t'] - 1e-9:
        out['switch_latency_s'] = float(switched[0] - fault['t'])
    if not run.has('detector'):
        return out
    d = run.detector
    out['detector_acting'] = bool(np.any(d['acting']))
    latched = np.isin(d['decision'], (DECISION_PARTIAL_LOSS, DECISION_FAILURE))
    decisions = []  # (decision time, motor, decision) of each latch or escalation
    for i in np.flatnonzero(latched):
        event = (float(d['decision_t'][i]), int(d['motor'][i]), int(d['decision'][i]))
        if not decisions or event != decisions[-1]:
            decisions.append(event)
    false_alarms = 0
    for when, motor, _decision in decisions:
        before_fault = fault is None or when < fault['t'] - 1e-9
        if before_fault or motor != fault['motor']:
            false_alarms += 1
    out['false_alarms'] = false_alarms
    running = np.isin(d['decision'], (DECISION_HEALTHY, DECISION_SUSPECT))
    if fault is not None:
        running &= d['t'] < fault['t'] - 1e-9
    scores = np.asarray(d['score'], dtype=float)[running]
    scores = scores[np.isfinite(scores)]
    if scores.size:
        out['detector_max_score'] = float(np.max(scores))
    if decisions:
        when, motor, decision = decisions[0]
        out['detected_motor'] = motor
        out['detector_decision'] = DECISION_NAMES[decision]
        if fault is not None and when >= fault['t'] - 1e-9:
            out['detection_latency_s'] = float(when - fault['t'])
    return out


def landed_within_tolerance(summary: dict, landing_tolerance_m: float,
                            max_touchdown_speed_mps: float) -> bool:
    """The verdict of a run: landed, with a landing error [m] within the tolerance and a
    touchdown speed [m/s] within its limit (a scenario's `success` section)."""
    return bool(summary.get('landed')) and summary.get('landing_error_m') is not None \
        and summary['landing_error_m'] <= landing_tolerance_m \
        and (summary.get('touchdown_speed_mps') or 0.0) <= max_touchdown_speed_mps

