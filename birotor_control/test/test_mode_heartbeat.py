"""The mode manager node's heartbeat schedule (mode_heartbeat.py), without ROS."""

import math

from birotor_control.mode_heartbeat import HeartbeatSchedule, invalid_odometry
from birotor_control.mode_manager import (
    FlightModeId,
    ModeManager,
    ModeManagerConfig,
    ScheduledFault,
    TransitionReason,
)
from birotor_control.mode_manager_parameters import PARAMETERS as MODE_MANAGER_PARAMETERS
from birotor_msgs_py.samples import OdometrySample
from birotor_node_kit.shared_parameters import LOOKAHEAD_PERIODS
from birotor_planner.planner_parameters import PARAMETERS as PLANNER_PARAMETERS

PERIOD_NS = 10_000_000


def _schedule(**config) -> HeartbeatSchedule:
    return HeartbeatSchedule(ModeManager(ModeManagerConfig(**config)), 0.01, LOOKAHEAD_PERIODS)


def _odometry(stamp_ns: int, z: float = 1.5) -> OdometrySample:
    return OdometrySample(stamp_ns, (0.0, 0.0, z), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0),
                          (0.0, 0.0, 0.0))


def test_the_first_odometry_steps_every_stamp_up_to_the_lookahead():
    schedule = _schedule()
    beats, skipped = schedule.on_odometry(0, _odometry(0))
    assert [b.stamp_ns for b in beats] == [0, PERIOD_NS, 2 * PERIOD_NS] and skipped == 0
    beats, _ = schedule.on_odometry(PERIOD_NS, _odometry(PERIOD_NS))
    assert [b.stamp_ns for b in beats] == [3 * PERIOD_NS]  # t_k + lookahead
    assert beats[0].status.mode == FlightModeId.NOMINAL
    assert beats[0].transition_ns == 0  # the startup transition, at the start


def test_stamps_an_odometry_skipped_are_stepped_without_it_and_counted():
    schedule = _schedule()
    schedule.on_odometry(0, _odometry(0))
    beats, skipped = schedule.on_odometry(3 * PERIOD_NS, _odometry(3 * PERIOD_NS))
    assert [b.stamp_ns for b in beats] == [3 * PERIOD_NS, 4 * PERIOD_NS, 5 * PERIOD_NS]
    assert skipped == 2 and schedule.skipped_heartbeats == 2
    assert schedule.step(5 * PERIOD_NS, None) is None  # out of date: not stepped again


def test_a_fault_switches_at_onset_plus_latency_on_the_lookahead_stamp():
    schedule = _schedule(scheduled_faults=(ScheduledFault(2, 0.0, 0.05),),
                         detection_latency_s=0.01)
    released, detected = [], None
    for k in range(10):
        for beat in schedule.on_odometry(k * PERIOD_NS, _odometry(k * PERIOD_NS))[0]:
            released += [(beat.stamp_ns, f.motor) for f in beat.status.faults_to_inject]
            if detected is None and beat.status.mode == FlightModeId.FAILURE_DETECTED:
                detected = beat
    assert released == [(4 * PERIOD_NS, 2)]  # one period ahead of its onset
    assert detected.stamp_ns == 6 * PERIOD_NS and detected.transition_ns == 6 * PERIOD_NS
    assert detected.status.reason == TransitionReason.FAULT_DETECTED


def test_invalid_odometry_is_stepped_as_invalid():
    schedule = _schedule()
    schedule.on_odometry(0, _odometry(0))
    beats, _ = schedule.on_odometry(PERIOD_NS, invalid_odometry(PERIOD_NS))
    assert math.isnan(invalid_odometry(PERIOD_NS).position_m[0])
    assert beats[0].status.odometry_failsafe == TransitionReason.FAILSAFE_INVALID_ODOMETRY


def test_the_mode_manager_and_the_planner_share_the_lookahead_default():
    defaults = {name: next(s.default for s in rows if s.name == 'lookahead_periods')
                for name, rows in (('mode_manager', MODE_MANAGER_PARAMETERS),
                                   ('planner', PLANNER_PARAMETERS))}
    assert defaults == {'mode_manager': LOOKAHEAD_PERIODS, 'planner': LOOKAHEAD_PERIODS}


def test_a_touchdown_from_before_the_first_odometry_is_not_taken():
    """By hand the latched touchdown of a vehicle that fell before the mode manager started
    comes at once: not taken; one from this flight is, for the next step only."""
    schedule = _schedule()
    assert not schedule.report_touchdown(45 * PERIOD_NS)  # before any odometry
    schedule.on_odometry(100 * PERIOD_NS, _odometry(100 * PERIOD_NS))
    assert not schedule.report_touchdown(50 * PERIOD_NS)  # older than the first odometry
    for k in range(101, 140):
        beats, _ = schedule.on_odometry(k * PERIOD_NS, _odometry(k * PERIOD_NS))
    assert {b.status.mode for b in beats} == {FlightModeId.NOMINAL}
    assert schedule.report_touchdown(140 * PERIOD_NS)
    beats, _ = schedule.on_odometry(140 * PERIOD_NS, _odometry(140 * PERIOD_NS))
    assert beats[-1].status.mode == FlightModeId.LANDED


def test_a_contact_is_stepped_once_with_the_first_odometry_at_or_after_it():
    """A contact of a vehicle not yet airborne is no landing, and must not become one when
    the vehicle climbs: stepped once, it is gone."""
    schedule = _schedule()
    schedule.on_odometry(0, _odometry(0, z=0.0))  # resting on the ground, NOMINAL
    assert schedule.report_touchdown(3 * PERIOD_NS)
    for k in range(1, 3):  # older odometry (waiting for its command) does not see it
        schedule.on_odometry(k * PERIOD_NS, _odometry(k * PERIOD_NS, z=0.0))
        assert schedule._contact_ns == 3 * PERIOD_NS
    schedule.on_odometry(3 * PERIOD_NS, _odometry(3 * PERIOD_NS, z=0.0))
    assert schedule._contact_ns is None
    modes = set()
    for k in range(4, 200):  # climbs at 1 m/s to 1.5 m and hovers there
        z = min(1.5, 0.01 * (k - 3))
        beats, _ = schedule.on_odometry(k * PERIOD_NS, _odometry(k * PERIOD_NS, z=z))
        modes |= {b.status.mode for b in beats}
    assert modes == {FlightModeId.NOMINAL}
