"""
Tests of the fault injector / flight-mode state machine (plain pytest, no ROS).

Steps are at t = k * DT (k = 1, 2, ...); the tests check the exact step of each transition.
"""

import math
from pathlib import Path
import re

from odometry_samples import odometry_at
import pytest

from birotor_control.mode_manager import (
    FlightModeId,
    ModeManager,
    ModeManagerConfig,
    ScheduledFault,
    TransitionReason,
    flight_mode_to_string,
    opposite_motor,
    scheduled_faults_from_lists,
    transition_reason_to_string,
)
from birotor_msgs_py.samples import OdometrySample

DT = 0.01
MODE = FlightModeId
REASON = TransitionReason
FLIGHT_MODE_MSG = (Path(__file__).resolve().parents[2] / 'birotor_msgs' / 'msg'
                   / 'FlightMode.msg')


def t_of(k: int) -> float:
    return k * DT


def hover(k: int, z: float = 1.0) -> OdometrySample:
    return odometry_at(t_of(k), (0.0, 0.0, z), (0.0, 0.0, 0.0))


def make(**kwargs) -> ModeManager:
    kwargs.setdefault('control_period_s', DT)
    return ModeManager(ModeManagerConfig(**kwargs))


def run(manager: ModeManager, k_last: int, odometry=hover, touchdown=None, k_first: int = 1):
    """Step from k_first to k_last; return {k: status}."""
    statuses = {}
    for k in range(k_first, k_last + 1):
        sample = odometry(k) if odometry is not None else None
        statuses[k] = manager.step(t_of(k), sample, bool(touchdown and touchdown(k)))
    return statuses


def first_step(statuses, mode: FlightModeId) -> int:
    return min(k for k, s in statuses.items() if s.mode == mode)


def off(*motors: int) -> tuple[bool, ...]:
    return tuple(m in motors for m in (1, 2, 3, 4))


# --- enums and message ----------------------------------------------------------------------

def _msg_constants(prefix: str) -> dict[str, int]:
    text = FLIGHT_MODE_MSG.read_text(encoding='utf-8')
    return {name: int(value) for name, value in
            re.findall(rf'^uint8\s+{prefix}_(\w+)\s*=\s*(\d+)', text, flags=re.MULTILINE)}


@pytest.mark.parametrize(('enum_cls', 'prefix'), [(FlightModeId, 'MODE'),
                                                  (TransitionReason, 'REASON')])
def test_enums_map_one_to_one_onto_flight_mode_msg(enum_cls, prefix):
    constants = _msg_constants(prefix)
    assert constants, f'no {prefix}_* constants found in {FLIGHT_MODE_MSG}'
    assert {e.name: int(e) for e in enum_cls} == constants


def test_to_string():
    assert flight_mode_to_string(MODE.EMERGENCY_LANDING) == 'EMERGENCY_LANDING'
    assert flight_mode_to_string(3) == 'LANDED'
    assert flight_mode_to_string(9) == 'UNKNOWN(9)'
    assert transition_reason_to_string(REASON.FAILSAFE_STALE_ODOMETRY) == (
        'FAILSAFE_STALE_ODOMETRY')
    assert transition_reason_to_string(42) == 'UNKNOWN(42)'
    assert str(MODE.DISARMED) == 'DISARMED' and str(REASON.OPERATOR) == 'OPERATOR'


@pytest.mark.parametrize(('motor', 'opposite'), [(1, 3), (2, 4), (3, 1), (4, 2)])
def test_opposite_motor(motor, opposite):
    assert opposite_motor(motor) == opposite


# --- the full path --------------------------------------------------------------------------

@pytest.mark.parametrize('latency_periods', [0, 1, 5])
def test_full_nominal_path_exact_steps(latency_periods):
    manager = make(detection_latency_s=latency_periods * DT, disarm_delay_s=0.5,
                   scheduled_faults=(ScheduledFault(2, 0.0, 0.5),))
    statuses = run(manager, 200, touchdown=lambda k: k == 120)
    k_fd, k_el = 50 + latency_periods, 51 + latency_periods

    assert statuses[1].mode == MODE.NOMINAL and statuses[1].reason == REASON.STARTUP
    assert statuses[1].motors_off == off() and statuses[1].failed_motor == 0
    # released one period ahead of the onset, exactly once
    assert [k for k, s in statuses.items() if s.faults_to_inject] == [49]
    assert statuses[49].fault_to_inject == ScheduledFault(2, 0.0, 0.5)
    assert statuses[50].fault_to_inject is None

    assert first_step(statuses, MODE.FAILURE_DETECTED) == k_fd
    assert statuses[k_fd - 1].mode == MODE.NOMINAL
    fd = statuses[k_fd]
    # the opposite motor is cut at the detection, not one period later
    assert (fd.reason, fd.failed_motor, fd.motors_off) == (REASON.FAULT_DETECTED, 2, off(2, 4))
    assert fd.transition_time_s == pytest.approx(t_of(k_fd))
    assert first_step(statuses, MODE.EMERGENCY_LANDING) == k_el  # exactly one period in FD
    el = statuses[k_el]
    assert (el.reason, el.failed_motor, el.motors_off) == (REASON.LAW_SWITCHED, 2, off(2, 4))
    assert [k for k, s in statuses.items() if s.plan_request] == [k_el]

    assert first_step(statuses, MODE.LANDED) == 120
    assert statuses[120].reason == REASON.TOUCHDOWN
    assert statuses[120].motors_off == off(2, 4)
    assert first_step(statuses, MODE.DISARMED) == 170
    assert statuses[170].reason == REASON.DISARM_AFTER_LANDING
    assert statuses[200].motors_off == off(1, 2, 3, 4) and statuses[200].failed_motor == 2

    history = manager.history
    assert [h.reason for h in history] == [
        REASON.STARTUP, REASON.FAULT_DETECTED, REASON.LAW_SWITCHED, REASON.TOUCHDOWN,
        REASON.DISARM_AFTER_LANDING]
    assert [h.to_mode for h in history] == [
        MODE.NOMINAL, MODE.FAILURE_DETECTED, MODE.EMERGENCY_LANDING, MODE.LANDED,
        MODE.DISARMED]
    assert [h.time_s for h in history] == pytest.approx(
        [t_of(1), t_of(k_fd), t_of(k_el), t_of(120), t_of(170)])
    assert all(h.mode_changed and h.detail for h in history)
    assert 'motor 2' in history[1].detail and 'threshold 0.50' in history[1].detail
    assert 'motors 2 and 4 off' in history[2].detail
    # every entry is handed out exactly once in new_transitions
    handed = [h for s in statuses.values() for h in s.new_transitions]
    assert handed == list(history)


@pytest.mark.parametrize(('motor', 'expected_off'), [(1, off(1, 3)), (3, off(1, 3)),
                                                     (2, off(2, 4)), (4, off(2, 4))])
def test_failed_motor_and_its_opposite_off(motor, expected_off):
    manager = make(scheduled_faults=(ScheduledFault(motor, 0.0, 0.2),))
    statuses = run(manager, 40)
    k_el = first_step(statuses, MODE.EMERGENCY_LANDING)
    assert statuses[k_el - 1].mode == MODE.FAILURE_DETECTED
    assert statuses[k_el - 1].motors_off == expected_off  # both cut at the detection
    assert statuses[k_el].failed_motor == motor
    assert statuses[k_el].motors_off == expected_off


@pytest.mark.parametrize('motor', [1, 2, 3, 4])
def test_paper_case_starts_in_emergency_landing(motor):
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=motor)
    statuses = run(manager, 30)
    first = statuses[1]
    assert first.mode == MODE.EMERGENCY_LANDING and first.reason == REASON.STARTUP
    assert first.failed_motor == motor
    assert first.motors_off == off(motor, opposite_motor(motor))
    assert [k for k, s in statuses.items() if s.plan_request] == [1]
    assert 'EMERGENCY_LANDING' in first.detail
    assert len(manager.history) == 1


def test_start_mode_accepts_the_name():
    config = ModeManagerConfig(start_mode='EMERGENCY_LANDING', initial_failed_motor=2)
    assert config.start_mode is MODE.EMERGENCY_LANDING


# --- partial loss, several faults -----------------------------------------------------------

@pytest.mark.parametrize('effectiveness', [0.5, 0.7, 1.0])
def test_partial_loss_at_or_above_threshold_is_recorded_without_switch(effectiveness):
    manager = make(scheduled_faults=(ScheduledFault(1, effectiveness, 0.2),))
    statuses = run(manager, 50)
    assert statuses[19].fault_to_inject == ScheduledFault(1, effectiveness, 0.2)
    assert all(s.mode == MODE.NOMINAL for s in statuses.values())
    assert all(s.failed_motor == 0 and s.motors_off == off() for s in statuses.values())
    assert not any(s.plan_request for s in statuses.values())
    entry = manager.history[-1]
    assert entry.reason == REASON.FAULT_DETECTED and not entry.mode_changed
    assert entry.time_s == pytest.approx(t_of(21)) and 'partial loss' in entry.detail


def test_threshold_is_configurable():
    manager = make(failure_effectiveness_threshold=0.8,
                   scheduled_faults=(ScheduledFault(1, 0.7, 0.2),))
    assert first_step(run(manager, 30), MODE.FAILURE_DETECTED) == 21


def test_partial_loss_then_failure_of_another_motor():
    manager = make(scheduled_faults=(ScheduledFault(4, 0.0, 0.6), ScheduledFault(1, 0.8, 0.3)))
    statuses = run(manager, 80)
    assert [k for k, s in statuses.items() if s.faults_to_inject] == [29, 59]
    assert statuses[29].fault_to_inject.motor == 1 and statuses[59].fault_to_inject.motor == 4
    assert first_step(statuses, MODE.FAILURE_DETECTED) == 61
    assert statuses[80].failed_motor == 4 and statuses[80].motors_off == off(2, 4)
    assert [h.reason for h in manager.history] == [
        REASON.STARTUP, REASON.FAULT_DETECTED, REASON.FAULT_DETECTED, REASON.LAW_SWITCHED]
    assert manager.history[1].to_mode == MODE.NOMINAL


@pytest.mark.parametrize(('second', 'text'), [(4, 'nothing changes'),
                                              (1, 'outside the scope of the paper'),
                                              (3, 'outside the scope of the paper')])
def test_second_failure_in_the_birotor_keeps_the_first(second, text):
    manager = make(scheduled_faults=(ScheduledFault(2, 0.0, 0.3),
                                     ScheduledFault(second, 0.0, 0.6)))
    statuses = run(manager, 80)
    assert statuses[80].mode == MODE.EMERGENCY_LANDING
    assert statuses[80].failed_motor == 2 and statuses[80].motors_off == off(2, 4)
    entry = manager.history[-1]
    assert entry.time_s == pytest.approx(t_of(61)) and entry.reason == REASON.FAULT_DETECTED
    assert not entry.mode_changed and text in entry.detail
    assert sum(s.plan_request for s in statuses.values()) == 1


def test_two_faults_due_on_the_same_step_are_both_released():
    manager = make(scheduled_faults=(ScheduledFault(1, 0.9, 0.3), ScheduledFault(3, 0.0, 0.3)))
    statuses = run(manager, 40)
    assert statuses[29].faults_to_inject == (ScheduledFault(1, 0.9, 0.3),
                                             ScheduledFault(3, 0.0, 0.3))
    assert statuses[29].fault_to_inject == ScheduledFault(1, 0.9, 0.3)
    assert first_step(statuses, MODE.FAILURE_DETECTED) == 31
    assert statuses[40].failed_motor == 3 and statuses[40].motors_off == off(1, 3)


def test_fault_released_on_the_first_step_if_onset_is_within_one_period():
    manager = make(scheduled_faults=(ScheduledFault(2, 0.0, 0.0),))
    statuses = run(manager, 5)
    assert statuses[1].fault_to_inject == ScheduledFault(2, 0.0, 0.0)
    assert statuses[1].mode == MODE.FAILURE_DETECTED  # t = 0.01 >= onset + latency


# --- touchdown ------------------------------------------------------------------------------

def _descent(k_ground: int, speed_mps: float = 0.5):
    """Descend at constant speed to reach the ground (z = 0) at step k_ground, then rest."""
    def odometry(k: int) -> OdometrySample:
        if k >= k_ground:
            return odometry_at(t_of(k), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        z = speed_mps * (t_of(k_ground) - t_of(k))
        return odometry_at(t_of(k), (0.0, 0.0, z), (0.0, 0.0, -speed_mps))
    return odometry


def test_touchdown_reported_in_emergency_landing():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=4,
                   disarm_delay_s=0.3)
    statuses = run(manager, 100, touchdown=lambda k: k == 40)
    assert first_step(statuses, MODE.LANDED) == 40
    assert 'reported by the simulator' in statuses[40].detail
    assert first_step(statuses, MODE.DISARMED) == 70


@pytest.mark.parametrize('dwell_periods', [0, 1, 20])
def test_touchdown_seen_in_the_state_after_the_dwell(dwell_periods):
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   touchdown_dwell_s=dwell_periods * DT)
    statuses = run(manager, 150, odometry=_descent(60))
    assert first_step(statuses, MODE.LANDED) == 60 + dwell_periods
    assert statuses[60 + dwell_periods].reason == REASON.TOUCHDOWN
    assert 'seen in the state' in statuses[60 + dwell_periods].detail


def test_touchdown_dwell_restarts_when_the_condition_breaks():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   touchdown_dwell_s=0.1)
    ground = _descent(10)

    def bounce(k: int) -> OdometrySample:
        if k == 15:  # a bounce: too fast for a touchdown
            return odometry_at(t_of(k), (0.0, 0.0, 0.0), (0.0, 0.0, 0.5))
        return ground(k)
    statuses = run(manager, 60, odometry=bounce)
    assert first_step(statuses, MODE.LANDED) == 26  # dwell from k = 16, not from k = 10


def test_touchdown_from_state_uses_the_velocity_norm():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   touchdown_dwell_s=0.0, touchdown_speed_mps=0.1)

    def sliding(k: int) -> OdometrySample:
        return odometry_at(t_of(k), (0.0, 0.0, 0.01), (0.08, 0.08, 0.0))  # |v| = 0.113
    statuses = run(manager, 30, odometry=sliding)
    assert all(s.mode == MODE.EMERGENCY_LANDING for s in statuses.values())


def test_normal_landing_in_nominal_cancels_pending_faults():
    manager = make(touchdown_dwell_s=0.0, disarm_delay_s=0.2,
                   scheduled_faults=(ScheduledFault(2, 0.0, 1.0),))
    statuses = run(manager, 150, odometry=_descent(50))
    assert first_step(statuses, MODE.LANDED) == 50
    assert 'cancelled' in statuses[50].detail and 'motor 2 at 1.000 s' in statuses[50].detail
    assert first_step(statuses, MODE.DISARMED) == 70
    assert not any(s.faults_to_inject for s in statuses.values())
    assert manager.cancelled_faults == (ScheduledFault(2, 0.0, 1.0),)
    assert all(s.failed_motor == 0 for s in statuses.values())


def test_fault_released_before_a_touchdown_is_recorded_on_the_ground():
    manager = make(scheduled_faults=(ScheduledFault(2, 0.0, 0.3),))
    statuses = run(manager, 60, touchdown=lambda k: k == 30)
    assert statuses[29].fault_to_inject is not None
    assert first_step(statuses, MODE.LANDED) == 30
    assert all(s.mode in (MODE.NOMINAL, MODE.LANDED) for s in statuses.values())
    assert 'on the ground' in manager.history[-1].detail
    assert statuses[60].failed_motor == 2 and statuses[60].motors_off == off(2)


def test_touchdown_before_takeoff_is_ignored():
    manager = make(touchdown_dwell_s=0.0)
    on_ground = lambda k: hover(k, z=0.0)  # noqa: E731
    statuses = run(manager, 50, odometry=on_ground, touchdown=lambda k: k == 10)
    assert all(s.mode == MODE.NOMINAL for s in statuses.values())
    statuses = run(manager, 80, odometry=_descent(70), k_first=51)  # airborne again: lands
    assert statuses[80].mode == MODE.LANDED


def test_touchdown_during_failure_detected_lands_after_the_switch():
    manager = make(scheduled_faults=(ScheduledFault(1, 0.0, 0.3),))
    statuses = run(manager, 40, touchdown=lambda k: k == 32)
    assert statuses[31].mode == MODE.FAILURE_DETECTED
    assert statuses[32].mode == MODE.EMERGENCY_LANDING and statuses[32].plan_request
    assert statuses[33].mode == MODE.LANDED and statuses[33].motors_off == off(1, 3)


@pytest.mark.parametrize(('delay_s', 'k_disarm'), [(0.0, 21), (0.05, 25), (1.0, 120)])
def test_disarm_delay(delay_s, k_disarm):
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   disarm_delay_s=delay_s)
    statuses = run(manager, 130, touchdown=lambda k: k == 20)
    assert first_step(statuses, MODE.LANDED) == 20
    assert first_step(statuses, MODE.DISARMED) == k_disarm
    assert statuses[k_disarm].motors_off == off(1, 2, 3, 4)


# --- odometry failsafes ---------------------------------------------------------------------

def test_stale_odometry_is_recorded_mode_kept_and_recovery_logged():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   odometry_timeout_periods=5)
    frozen = hover(20)

    def odometry(k: int) -> OdometrySample:
        return frozen if 20 <= k < 40 else hover(k)  # the node passes its latest sample
    statuses = run(manager, 50, odometry=odometry)
    assert statuses[24].odometry_failsafe is None
    stale = statuses[25]
    assert stale.mode == MODE.EMERGENCY_LANDING
    assert stale.reason == REASON.FAILSAFE_STALE_ODOMETRY
    assert stale.odometry_failsafe == REASON.FAILSAFE_STALE_ODOMETRY
    assert 'no new sample for 5 periods' in stale.detail
    assert stale.transition_time_s == pytest.approx(t_of(25))
    recovered = statuses[40]
    assert recovered.odometry_failsafe is None and recovered.detail.startswith('recovered')
    assert recovered.reason == REASON.FAILSAFE_STALE_ODOMETRY
    assert all(s.mode == MODE.EMERGENCY_LANDING for s in statuses.values())
    assert [h.time_s for h in manager.history[1:]] == pytest.approx([t_of(25), t_of(40)])


def test_none_odometry_counts_as_missing():
    manager = make(odometry_timeout_periods=3)
    statuses = run(manager, 10, odometry=lambda k: hover(k) if k < 5 else None)
    assert [k for k, s in statuses.items() if s.new_transitions] == [1, 7]
    assert statuses[7].reason == REASON.FAILSAFE_STALE_ODOMETRY


@pytest.mark.parametrize(('bad', 'text'), [
    (odometry_at(t_of(10), (0.0, math.nan, 1.0), (0.0, 0.0, 0.0)), 'non-finite'),
    (odometry_at(t_of(10), (0.0, 0.0, 1.0), (math.inf, 0.0, 0.0)), 'non-finite'),
    (odometry_at(t_of(10), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 'position jumped'),
    (odometry_at(t_of(10), (0.0, 0.0, 1.0), (3.0, 0.0, 0.0)), 'velocity jumped'),
])
def test_invalid_odometry_is_recorded_ignored_for_touchdown_and_recovers(bad, text):
    # the jump to z = 0 at rest would be a touchdown (dwell 0) if it were used
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   touchdown_dwell_s=0.0, max_position_jump_m=0.5, max_velocity_jump_mps=2.0)
    statuses = run(manager, 20, odometry=lambda k: bad if k == 10 else hover(k))
    invalid = statuses[10]
    assert invalid.mode == MODE.EMERGENCY_LANDING
    assert invalid.reason == REASON.FAILSAFE_INVALID_ODOMETRY
    assert invalid.odometry_failsafe == REASON.FAILSAFE_INVALID_ODOMETRY
    assert text in invalid.detail
    assert statuses[11].detail.startswith('recovered') and statuses[11].odometry_failsafe is None
    assert all(s.mode == MODE.EMERGENCY_LANDING for s in statuses.values())


def test_a_real_position_reset_is_accepted_once_enough_time_has_passed():
    manager = make(max_position_jump_m=0.1)

    def odometry(k: int) -> OdometrySample:
        return hover(k) if k <= 10 else odometry_at(t_of(k), (0.45, 0.0, 1.0), (0, 0, 0))
    statuses = run(manager, 20, odometry=odometry)
    assert statuses[11].reason == REASON.FAILSAFE_INVALID_ODOMETRY
    # 0.45 m from the last valid sample (k = 10): accepted after 5 periods (0.5 m allowed)
    assert statuses[15].detail.startswith('recovered')
    assert statuses[14].odometry_failsafe == REASON.FAILSAFE_INVALID_ODOMETRY


def test_jump_limit_scales_with_the_gap_between_samples():
    manager = make(max_position_jump_m=0.1, odometry_timeout_periods=10)

    def odometry(k: int):
        if k <= 10:
            return hover(k)
        return None if k < 15 else odometry_at(t_of(k), (0.45, 0.0, 1.0), (0, 0, 0))
    statuses = run(manager, 16, odometry=odometry)
    assert all(s.odometry_failsafe is None for s in statuses.values())


def test_invalid_then_missing_becomes_stale():
    manager = make(odometry_timeout_periods=3)
    nan = odometry_at(t_of(5), (math.nan, 0.0, 1.0), (0.0, 0.0, 0.0))
    statuses = run(manager, 12, odometry=lambda k: hover(k) if k < 5 else nan)
    assert statuses[5].reason == REASON.FAILSAFE_INVALID_ODOMETRY
    assert statuses[8].reason == REASON.FAILSAFE_STALE_ODOMETRY
    assert statuses[12].odometry_failsafe == REASON.FAILSAFE_STALE_ODOMETRY


@pytest.mark.parametrize('start', [MODE.NOMINAL, MODE.EMERGENCY_LANDING])
def test_odometry_that_never_comes_back_disarms_in_flight(start):
    manager = make(start_mode=start, initial_failed_motor=2 if start else 0,
                   failsafe_disarm_s=1.0)
    statuses = run(manager, 200, odometry=lambda k: hover(k) if k <= 30 else hover(30))
    assert all(s.mode == start for k, s in statuses.items() if k < 130)
    disarmed = statuses[130]  # 1.0 s after the last valid sample (k = 30)
    assert disarmed.mode == MODE.DISARMED
    assert disarmed.reason == REASON.FAILSAFE_STALE_ODOMETRY
    assert 'cannot see itself' in disarmed.detail
    assert disarmed.motors_off == off(1, 2, 3, 4)


def test_no_odometry_ever_disarms_after_the_failsafe_time_from_the_first_step():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=1,
                   failsafe_disarm_s=0.5)
    statuses = run(manager, 60, odometry=None)
    assert 'no odometry received yet' in statuses[5].detail
    assert first_step(statuses, MODE.DISARMED) == 51


def test_failsafe_disarm_can_be_disabled_and_is_not_applied_when_landed():
    manager = make(failsafe_disarm_s=math.inf)
    assert all(s.mode == MODE.NOMINAL for s in run(manager, 300, odometry=None).values())
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   disarm_delay_s=3.0, failsafe_disarm_s=0.2)
    statuses = run(manager, 200, odometry=lambda k: hover(min(k, 11)),
                   touchdown=lambda k: k == 10)
    assert all(s.mode == MODE.LANDED for k, s in statuses.items() if k >= 10)


# --- run-time injection and operator --------------------------------------------------------

def test_run_time_injection_follows_the_scheduled_path():
    manager = make(detection_latency_s=0.02)
    run(manager, 10)
    accepted, message = manager.inject(3, 0.0, t_of(10), 0.2)
    assert accepted and message.startswith('accepted') and 'motor 3' in message
    (pending,) = manager.pending_faults
    assert (pending.motor, pending.effectiveness) == (3, 0.0)
    assert pending.onset_time_s == pytest.approx(0.3)
    statuses = run(manager, 50, k_first=11)
    assert [k for k, s in statuses.items() if s.faults_to_inject] == [29]
    assert first_step(statuses, MODE.FAILURE_DETECTED) == 32
    assert first_step(statuses, MODE.EMERGENCY_LANDING) == 33
    assert statuses[50].motors_off == off(1, 3)


def test_run_time_injection_without_delay_is_released_on_the_next_step():
    manager = make(detection_latency_s=0.0)
    run(manager, 10)
    accepted, _ = manager.inject(2, 0.0, 0.105)
    assert accepted
    statuses = run(manager, 13, k_first=11)
    assert statuses[11].fault_to_inject == ScheduledFault(2, 0.0, 0.105)
    assert statuses[11].mode == MODE.FAILURE_DETECTED  # 0.11 >= onset + 0: the same step


def test_run_time_partial_loss_is_accepted_and_says_so():
    accepted, message = make().inject(1, 0.8, 0.0, 0.0)
    assert accepted and 'partial loss' in message


@pytest.mark.parametrize(('args', 'text'), [
    ((0, 0.0, 1.0, 0.0), 'motor must be an integer in [1, 4]'),
    ((5, 0.0, 1.0, 0.0), 'motor must be an integer in [1, 4]'),
    ((2.0, 0.0, 1.0, 0.0), 'motor must be an integer in [1, 4]'),
    ((True, 0.0, 1.0, 0.0), 'motor must be an integer in [1, 4]'),
    ((2, -0.1, 1.0, 0.0), 'effectiveness must be a finite number in [0, 1]'),
    ((2, 1.5, 1.0, 0.0), 'effectiveness must be a finite number in [0, 1]'),
    ((2, math.nan, 1.0, 0.0), 'effectiveness must be a finite number in [0, 1]'),
    ((2, 0.0, math.inf, 0.0), 't_s must be a finite time'),
    ((2, 0.0, 1.0, -0.5), 'delay_s must be a finite number >= 0'),
    ((2, 0.0, 1.0, math.nan), 'delay_s must be a finite number >= 0'),
])
def test_run_time_injection_refused_with_reason(args, text):
    manager = make()
    accepted, message = manager.inject(*args)
    assert not accepted and message.startswith('refused') and text in message
    assert manager.pending_faults == ()


def test_run_time_injection_refused_on_the_ground():
    manager = make(start_mode=MODE.EMERGENCY_LANDING, initial_failed_motor=2,
                   disarm_delay_s=0.05)
    run(manager, 10, touchdown=lambda k: k == 10)
    assert manager.mode == MODE.LANDED
    accepted, message = manager.inject(1, 0.0, t_of(10))
    assert not accepted and 'LANDED' in message and 'tests nothing' in message
    run(manager, 15, k_first=11)
    assert manager.mode == MODE.DISARMED
    accepted, message = manager.inject(1, 0.0, t_of(15))
    assert not accepted and 'DISARMED' in message
    assert manager.pending_faults == ()


@pytest.mark.parametrize('start', [MODE.NOMINAL, MODE.EMERGENCY_LANDING])
def test_operator_disarm(start):
    manager = make(start_mode=start, initial_failed_motor=3 if start else 0,
                   scheduled_faults=(ScheduledFault(2, 0.0, 1.0),))
    run(manager, 20)
    accepted, message = manager.request_disarm(0.205)
    assert accepted and start.name in message
    assert manager.status.mode == MODE.DISARMED and manager.status.reason == REASON.OPERATOR
    assert manager.status.transition_time_s == pytest.approx(0.205)
    status = manager.step(t_of(21), hover(21), False)
    assert status.mode == MODE.DISARMED and status.motors_off == off(1, 2, 3, 4)
    assert [h.reason for h in status.new_transitions] == [REASON.OPERATOR]
    assert manager.request_disarm(0.3) == (False, 'refused: already DISARMED')
    assert not any(s.faults_to_inject for s in run(manager, 150, k_first=22).values())
    assert manager.cancelled_faults == (ScheduledFault(2, 0.0, 1.0),)


def test_operator_disarm_before_the_first_step():
    manager = make()
    assert manager.request_disarm(0.0)[0]
    assert [h.reason for h in manager.history] == [REASON.STARTUP, REASON.OPERATOR]
    assert manager.step(t_of(1), hover(1)).mode == MODE.DISARMED


# --- time, configuration --------------------------------------------------------------------

@pytest.mark.parametrize('t_bad', [0.05, 0.1, math.nan])
def test_step_time_must_increase_and_be_finite(t_bad):
    manager = make()
    manager.step(0.1, hover(10), False)
    with pytest.raises(ValueError, match='t_s must'):
        manager.step(t_bad, hover(10), False)


def test_defaults():
    config = ModeManagerConfig()
    assert config.control_period_s == 0.01 and config.detection_latency_s == 0.01
    assert config.failure_effectiveness_threshold == 0.5 and config.failsafe_disarm_s == 1.0
    assert config.start_mode is MODE.NOMINAL and config.initial_failed_motor == 0
    status = ModeManager().status
    assert status.mode == MODE.NOMINAL and status.reason == REASON.STARTUP


@pytest.mark.parametrize(('kwargs', 'field_name', 'valid'), [
    ({'control_period_s': 0.0}, 'control_period_s', '> 0'),
    ({'control_period_s': math.nan}, 'control_period_s', '> 0'),
    ({'detection_latency_s': -0.01}, 'detection_latency_s', '>= 0'),
    ({'detection_latency_s': math.inf}, 'detection_latency_s', '>= 0'),
    ({'failure_effectiveness_threshold': 0.0}, 'failure_effectiveness_threshold', '(0, 1]'),
    ({'failure_effectiveness_threshold': 1.2}, 'failure_effectiveness_threshold', '(0, 1]'),
    ({'touchdown_height_m': -0.1}, 'touchdown_height_m', '> 0'),
    ({'touchdown_speed_mps': 0.0}, 'touchdown_speed_mps', '> 0'),
    ({'touchdown_dwell_s': -1.0}, 'touchdown_dwell_s', '>= 0'),
    ({'ground_height_m': math.nan}, 'ground_height_m', 'finite'),
    ({'disarm_delay_s': -1.0}, 'disarm_delay_s', '>= 0'),
    ({'odometry_timeout_periods': 0}, 'odometry_timeout_periods', '>= 1'),
    ({'odometry_timeout_periods': 2.5}, 'odometry_timeout_periods', '>= 1'),
    ({'max_position_jump_m': 0.0}, 'max_position_jump_m', '> 0'),
    ({'max_velocity_jump_mps': -2.0}, 'max_velocity_jump_mps', '> 0'),
    ({'failsafe_disarm_s': 0.0}, 'failsafe_disarm_s', '> 0'),
    ({'failsafe_disarm_s': '1'}, 'failsafe_disarm_s', '> 0'),
    ({'scheduled_faults': (1, 0.0, 1.0)}, 'scheduled_faults[0]', 'ScheduledFault'),
    ({'scheduled_faults': 'motor 1'}, 'scheduled_faults', 'sequence'),
    ({'start_mode': MODE.LANDED}, 'start_mode', 'NOMINAL (0) or EMERGENCY_LANDING (2)'),
    ({'start_mode': MODE.EMERGENCY_LANDING}, 'initial_failed_motor', '[1, 4]'),
    ({'start_mode': MODE.EMERGENCY_LANDING, 'initial_failed_motor': 5},
     'initial_failed_motor', '[1, 4]'),
    ({'initial_failed_motor': 2}, 'initial_failed_motor', '0 (none)'),
])
def test_config_validation_names_the_field_and_range(kwargs, field_name, valid):
    with pytest.raises(ValueError) as error:
        ModeManagerConfig(**kwargs)
    assert field_name in str(error.value) and valid in str(error.value)


@pytest.mark.parametrize(('args', 'field_name', 'valid'), [
    ((0, 0.0, 1.0), 'motor', '[1, 4]'),
    ((1, 1.1, 1.0), 'effectiveness', '[0, 1]'),
    ((1, 0.0, -1.0), 'onset_time_s', '>= 0'),
    ((1, 0.0, math.inf), 'onset_time_s', '>= 0'),
])
def test_scheduled_fault_validation(args, field_name, valid):
    with pytest.raises(ValueError) as error:
        ScheduledFault(*args)
    assert field_name in str(error.value) and valid in str(error.value)


def test_scheduled_faults_from_lists():
    assert scheduled_faults_from_lists([2, 1], [0.0, 0.7], [1.0, 2.0]) == (
        ScheduledFault(2, 0.0, 1.0), ScheduledFault(1, 0.7, 2.0))
    with pytest.raises(ValueError, match='same length'):
        scheduled_faults_from_lists([2], [0.0, 0.7], [1.0])
    with pytest.raises(ValueError, match=r'scheduled fault \[1\]: motor'):
        scheduled_faults_from_lists([2, 7], [0.0, 0.7], [1.0, 2.0])


