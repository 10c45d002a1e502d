"""The mode manager's RECOVERY phase (mode_manager.py, 'Recovery') and its odometry fields."""

import math

from odometry_samples import odometry_at
import pytest

from birotor_control.mode_manager import (
    FlightModeId,
    ModeManager,
    ModeManagerConfig,
    ScheduledFault,
    TransitionReason,
    is_recovered,
    recovery_summary,
    tilt_and_rates,
)
from birotor_msgs_py.samples import OdometrySample

DT = 0.01
MODE, REASON = FlightModeId, TransitionReason


def tilted(deg: float) -> tuple[float, float, float, float]:
    """A quaternion (w, x, y, z) tilted deg about body x."""
    half = math.radians(deg) / 2.0
    return (math.cos(half), math.sin(half), 0.0, 0.0)


def sample(k: int, tilt_deg: float = 0.0, rates=(0.0, 0.0, -7.0),
           speed: float = 0.0) -> OdometrySample:
    return odometry_at(k * DT, (0.0, 0.0, 1.5), (speed, 0.0, 0.0), tilted(tilt_deg), rates)


def fly(config: ModeManagerConfig, state, steps: int = 400, touchdown_at: int | None = None):
    """Step k = 1..steps with state(k) -> OdometrySample; {k: status}."""
    manager = ModeManager(config)
    return manager, {k: manager.step(k * DT, state(k), touchdown_at is not None
                                     and k >= touchdown_at) for k in range(1, steps + 1)}


def config(**kwargs) -> ModeManagerConfig:
    kwargs.setdefault('scheduled_faults', (ScheduledFault(2, 0.0, 1.0),))
    kwargs.setdefault('detection_latency_s', 0.05)
    return ModeManagerConfig(control_period_s=DT, recovery_enabled=True, **kwargs)


def _tumble_then_settle(k: int) -> OdometrySample:
    """Level before the fault, tumbling after it, settled from k = 150 on."""
    if k < 100:
        return sample(k)
    if k < 150:
        return sample(k, tilt_deg=40.0, rates=(6.0, 2.0, -3.0), speed=1.5)
    return sample(k, tilt_deg=3.0, rates=(0.2, 0.1, -7.0), speed=0.3)


def test_recovery_holds_then_plans_once_recovered_for_the_dwell():
    manager, s = fly(config(), _tumble_then_settle)
    k_fd = min(k for k in s if s[k].mode == MODE.FAILURE_DETECTED)
    assert k_fd == 105  # onset 1.0 s + 50 ms
    assert s[k_fd].motors_off == (False, True, False, True)  # both cut at the detection
    k_rec = k_fd + 1
    assert s[k_rec].mode == MODE.RECOVERY and s[k_rec].reason == REASON.LAW_SWITCHED
    assert s[k_rec].hold_request and not s[k_rec].plan_request
    assert [k for k in s if s[k].hold_request] == [k_rec]
    k_el = min(k for k in s if s[k].mode == MODE.EMERGENCY_LANDING)
    # recovered samples from k = 150; the dwell of 0.1 s is spanned at k = 160
    assert k_el == 160 and s[k_el].reason == REASON.RECOVERED
    assert [k for k in s if s[k].plan_request] == [k_el]
    assert 'tilt 3.0 deg' in s[k_el].detail and 'speed 0.30 m/s' in s[k_el].detail
    assert all(s[k].mode == MODE.RECOVERY for k in range(k_rec, k_el))


def test_a_sample_that_breaks_the_run_restarts_the_dwell():
    def state(k):
        return sample(k, tilt_deg=40.0) if k == 155 else _tumble_then_settle(k)

    _, s = fly(config(), state)
    assert min(k for k in s if s[k].mode == MODE.EMERGENCY_LANDING) == 166


def test_recovery_times_out_into_the_landing_anyway():
    def state(k):
        return sample(k) if k < 100 else sample(k, tilt_deg=30.0, speed=0.2)

    _, s = fly(config(recovery_timeout_s=1.0), state)
    k_el = min(k for k in s if s[k].mode == MODE.EMERGENCY_LANDING)
    assert k_el == 106 + 100 and s[k_el].reason == REASON.RECOVERY_TIMEOUT
    assert s[k_el].plan_request and 'not recovered within 1.000 s' in s[k_el].detail


def test_touchdown_during_recovery_lands():
    _, s = fly(config(), lambda k: sample(k, tilt_deg=40.0) if k >= 100 else sample(k),
               steps=200, touchdown_at=120)
    k_landed = min(k for k in s if s[k].mode == MODE.LANDED)
    assert s[k_landed].reason == REASON.TOUCHDOWN and k_landed in (120, 121)
    assert not any(s[k].mode == MODE.EMERGENCY_LANDING for k in s)


def test_a_level_spinning_vehicle_recovers_once_its_speed_drops():
    def state(k):
        return sample(k, speed=0.2 if k >= 150 else 2.0)

    _, s = fly(config(), state)
    k_el = min(k for k in s if s[k].mode == MODE.EMERGENCY_LANDING)
    assert k_el == 160 and s[k_el].reason == REASON.RECOVERED


def test_recovery_disabled_keeps_the_direct_switch():
    _, s = fly(ModeManagerConfig(control_period_s=DT, detection_latency_s=0.05,
                                 scheduled_faults=(ScheduledFault(2, 0.0, 1.0),)),
               _tumble_then_settle, steps=120)
    assert s[106].mode == MODE.EMERGENCY_LANDING and s[106].plan_request
    assert not any(st.mode == MODE.RECOVERY or st.hold_request for st in s.values())


def test_recovered_thresholds_and_summary():
    cfg = ModeManagerConfig()
    assert is_recovered(sample(0, tilt_deg=14.0), cfg)
    assert not is_recovered(sample(0, tilt_deg=16.0), cfg)
    assert not is_recovered(sample(0, rates=(1.2, 1.2, 0.0)), cfg)  # |(p, q)| 1.7 rad/s
    assert is_recovered(sample(0, rates=(0.0, 0.0, -20.0)), cfg)  # the spin does not count
    assert not is_recovered(sample(0, speed=1.5), cfg)
    tilt, rates = tilt_and_rates(sample(0, tilt_deg=90.0, rates=(3.0, 4.0, 0.0)))
    assert tilt == pytest.approx(math.pi / 2) and rates == pytest.approx(5.0)
    assert recovery_summary(sample(0, tilt_deg=90.0, rates=(3.0, 4.0, 0.0), speed=0.5)) == (
        'tilt 90.0 deg, tilt rate 5.00 rad/s, speed 0.50 m/s')


@pytest.mark.parametrize(('field', 'value'), [
    ('recovery_max_tilt_rad', 0.0), ('recovery_max_tilt_rate_rad_s', -1.0),
    ('recovery_max_speed_mps', math.nan), ('recovery_dwell_s', -0.1),
    ('recovery_timeout_s', 0.0), ('recovery_enabled', 1)])
def test_recovery_config_names_the_bad_field(field, value):
    with pytest.raises(ValueError, match=field):
        ModeManagerConfig(**{field: value})
