"""Tests of the propeller-loss detector (failure_detector.py) in closed loop with the simulator.

The nominal law flies the real Simulator (birotor_tools.detector_loop); the detector sees only the
measured odometry and the commanded speeds. Onsets are drawn inside a control period so the
latency statistics cover every phase of the fault against the sampling.
"""

import math

import numpy as np
import pytest

from birotor_control.failure_detector import (
    Cause,
    Decision,
    FailureDetector,
    FailureDetectorConfig,
    cause_to_string,
    decision_to_string,
)
from birotor_sim.simulator import MotorFault, NoiseConfig
from birotor_tools.detector_loop import (
    Disturbance,
    detector_config,
    fastest_legs,
    fly,
    forward_flight,
    hover,
    mismatched_vehicle,
)

CASE_B = NoiseConfig.paper_case_b()
HOVER_ONSET_S = 1.0
FORWARD_ONSET_S = 2.5  # mid-leg, at about 1 m/s
STATES = {'hover': (hover, HOVER_ONSET_S), 'forward': (forward_flight, FORWARD_ONSET_S)}


def _onset(base_s: float, seed: int) -> float:
    """An onset at a seeded phase inside the control period after base_s."""
    return base_s + float(np.random.default_rng(seed).uniform(0.0, 0.01))


@pytest.mark.parametrize('state', sorted(STATES))
@pytest.mark.parametrize('motor', [1, 2, 3, 4])
def test_complete_loss_detected_and_named_without_noise(state, motor):
    make, base = STATES[state]
    onset = base + 0.004
    result = fly(make(), base + 1.0, fault=MotorFault(motor, 0.0, onset))
    decision = result.decision
    assert decision is not None, 'complete loss not detected'
    assert decision.decision == Decision.FAILURE
    assert decision.motor == motor
    assert decision.cause == Cause.FAST_RESIDUAL
    assert 0.0 < decision.time_s - onset <= 0.02
    assert decision.effectiveness < 0.3


@pytest.mark.parametrize('state', sorted(STATES))
def test_case_b_noise_latency_p95_within_30_ms_and_motor_always_right(state):
    """Paper case-B noise, 4 motors x 15 seeds per flight state: p95 <= 30 ms (aim 20 ms)."""
    make, base = STATES[state]
    trajectory = make()
    latencies, named = [], []
    for motor in (1, 2, 3, 4):
        for seed in range(15):
            onset = _onset(base, 100 * motor + seed)
            result = fly(trajectory, base + 0.5, noise=CASE_B, seed=seed,
                         fault=MotorFault(motor, 0.0, onset))
            assert result.decision is not None, f'motor {motor} seed {seed}: not detected'
            latencies.append(result.decision.time_s - onset)
            named.append(result.decision.motor == motor)
    assert all(named), 'a run named the wrong motor'
    p95 = float(np.percentile(latencies, 95))
    assert p95 <= 0.030, f'p95 latency {p95 * 1e3:.1f} ms'
    assert min(latencies) > 0.0


@pytest.mark.parametrize('effectiveness,expected', [(0.3, Decision.FAILURE),
                                                    (0.7, Decision.PARTIAL_LOSS),
                                                    (0.8, Decision.PARTIAL_LOSS)])
@pytest.mark.parametrize('motor', [2, 3])
def test_partial_losses_with_case_b_noise(effectiveness, expected, motor):
    onset = _onset(HOVER_ONSET_S, motor)
    result = fly(hover(), HOVER_ONSET_S + 1.5, noise=CASE_B, seed=motor,
                 fault=MotorFault(motor, effectiveness, onset))
    decision = result.decision
    assert decision is not None, f'loss {1 - effectiveness:.2f} not detected'
    assert decision.decision == expected
    assert decision.motor == motor
    assert decision.time_s - onset < 0.5
    assert abs(decision.effectiveness - effectiveness) < 0.2


def test_known_miss_loss_below_the_floor_is_not_detected():
    """Known miss: an 8 % loss (effectiveness 0.92) in hover stays below min_loss."""
    result = fly(hover(), 6.0, noise=CASE_B, seed=3, fault=MotorFault(2, 0.92, 1.0))
    assert result.decision is None


def test_known_miss_thrust_drop_longer_than_the_dwell_is_a_failure():
    """Known limitation: a rotor giving no thrust for 30 ms is indistinguishable from a lost
    propeller over those 30 ms; the detector latches it as a failure of that rotor."""
    dip = Disturbance(steps=((2.0, 1, -1.0, 0.03),))
    result = fly(hover(), 3.0, noise=CASE_B, seed=4, disturbance=dip)
    assert result.decision is not None and result.decision.motor == 1


def test_healthy_hover_with_case_b_noise_never_trips():
    result = fly(hover(duration_s=60.0), 60.0, noise=CASE_B, seed=11)
    assert result.decision is None
    decisions = {s.decision for s in result.statuses}
    assert Decision.FAILURE not in decisions and Decision.PARTIAL_LOSS not in decisions


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_aggressive_flight_gusts_and_mismatch_never_trip(seed):
    """Fastest legs (2 m/s, 3 m/s^2), case-B noise, gust-like thrust fluctuations (2 % per
    rotor, 5 % together, 0.2 s) and a vehicle whose mass (+-10 %) and inertia (+-20 %) differ
    from the model."""
    rng = np.random.default_rng(seed)
    vehicle = mismatched_vehicle(rng)
    trajectory = fastest_legs(rng, n_legs=6)
    gusts = Disturbance(thrust_sigma=0.02, common_sigma=0.05, correlation_s=0.2)
    result = fly(trajectory, min(trajectory.duration_s, 40.0), noise=CASE_B, seed=seed,
                 vehicle=vehicle, disturbance=gusts)
    assert result.max_speed_mps > 1.5, 'the legs were not flown fast'
    assert result.decision is None, (
        f'false alarm at {result.decision.time_s:.2f} s: motor {result.decision.motor}')


def test_mismatch_extremes_do_not_trip():
    """Mass and inertia at the corners of the campaign's range, aggressive legs."""
    from birotor_sim.vehicle import VehicleParams
    rng = np.random.default_rng(5)
    trajectory = fastest_legs(rng, n_legs=4)
    for mass, inertia in ((1.1, 1.2), (0.9, 0.8), (1.1, 0.8), (0.9, 1.2)):
        base = VehicleParams()
        vehicle = VehicleParams(mass_kg=base.mass_kg * mass,
                                inertia_kg_m2=tuple(v * inertia for v in base.inertia_kg_m2))
        result = fly(trajectory, min(trajectory.duration_s, 25.0), noise=CASE_B, seed=7,
                     vehicle=vehicle)
        assert result.decision is None, f'mass x{mass}, inertia x{inertia}: false alarm'


def test_short_spike_does_not_latch():
    """A rotor with no thrust for one control period, and a gyro glitch of 3 rad/s."""
    spike = Disturbance(steps=((2.0, 2, -1.0, 0.01),))
    result = fly(hover(), 3.0, noise=CASE_B, seed=5, disturbance=spike)
    assert result.decision is None
    assert any(s.decision == Decision.SUSPECT for s in result.statuses)

    def glitch(t, meas, command):
        if abs(t - 2.0) < 1e-9:
            rates = np.array(meas.angular_velocity_rad_s) + np.array([3.0, 0.0, 0.0])
            return t, meas.orientation_wxyz, rates, meas.velocity_mps, command
        return None

    result = fly(hover(), 3.0, noise=CASE_B, seed=6, corrupt=glitch)
    assert result.decision is None


def test_gap_resets_the_dwell_and_keeps_the_latch():
    onset = 1.003
    plain = fly(hover(), 1.5, noise=CASE_B, seed=8, fault=MotorFault(4, 0.0, onset))
    first = next(s.time_s for s in plain.statuses if s.decision == Decision.SUSPECT)
    assert plain.decision.time_s == pytest.approx(first + 0.01)

    def drop_after_first(t, meas, command):
        return 'skip' if abs(t - (first + 0.01)) < 1e-9 else None

    gapped = fly(hover(), 1.5, noise=CASE_B, seed=8, fault=MotorFault(4, 0.0, onset),
                 corrupt=drop_after_first)
    gap_status = next(s for s in gapped.statuses if s.time_s > first + 0.015)
    assert gap_status.cause == Cause.GAP and gap_status.decision == Decision.WAITING
    # refilled on the sample after the gap, flagged on the next, decided one dwell later
    assert gapped.decision.time_s >= first + 0.04 - 1e-9
    assert gapped.decision.motor == 4

    def nan_after_latch(t, meas, command):
        if t > plain.decision.time_s + 1e-9:
            return t, meas.orientation_wxyz, [math.nan] * 3, meas.velocity_mps, command
        return None

    latched = fly(hover(), 1.5, noise=CASE_B, seed=8, fault=MotorFault(4, 0.0, onset),
                  corrupt=nan_after_latch, stop_after_s=0.03)
    after = latched.statuses[-1]
    assert after.decision == Decision.FAILURE and after.motor == 4


def test_nan_resets_the_dwell():
    onset = 1.003
    plain = fly(hover(), 1.5, noise=CASE_B, seed=9, fault=MotorFault(1, 0.0, onset))
    first = next(s.time_s for s in plain.statuses if s.decision == Decision.SUSPECT)

    def nan_next(t, meas, command):
        if abs(t - (first + 0.01)) < 1e-9:
            return t, meas.orientation_wxyz, meas.angular_velocity_rad_s, meas.velocity_mps, [
                math.nan] * 4
        return None

    result = fly(hover(), 1.5, noise=CASE_B, seed=9, fault=MotorFault(1, 0.0, onset),
                 corrupt=nan_next)
    invalid = next(s for s in result.statuses if abs(s.time_s - (first + 0.01)) < 1e-9)
    assert invalid.cause == Cause.INVALID_INPUT
    assert result.decision.time_s > plain.decision.time_s
    assert result.decision.motor == 1


def test_configure_keeps_the_latch_reset_clears_it():
    result = fly(hover(), 1.2, fault=MotorFault(3, 0.0, 1.0), stop_at_decision=True)
    assert result.decision is not None
    detector = FailureDetector(detector_config(NoiseConfig()))
    # replay the latch through a fresh detector fed by the same loop
    q, w, v = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    hover_speed = 404.4
    status = detector.update(0.0, q, w, v, None)
    assert status.decision == Decision.WAITING
    status = detector.update(0.01, q, w, v, [hover_speed] * 4)
    assert status.decision == Decision.HEALTHY
    # body rolls negative as if motor 2 gave nothing for two periods
    alpha = -0.21 * 1.8e-5 * hover_speed ** 2 / 3.4e-3
    status = detector.update(0.02, q, (alpha * 0.01, 0.0, 0.0), v, [hover_speed] * 4)
    status = detector.update(0.03, q, (alpha * 0.02, 0.0, 0.0), v, [hover_speed] * 4)
    assert status.decision == Decision.FAILURE and status.motor == 2
    detector.configure(detector_config(CASE_B))
    assert detector.update(0.04, q, w, v, [hover_speed] * 4).motor == 2
    detector.reset()
    assert detector.update(0.05, q, w, v, None).decision == Decision.WAITING


def test_inactive_reports_disabled_and_restarts():
    detector = FailureDetector()
    q, w, v = (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    assert detector.update(0.0, q, w, v, None, active=False).decision == Decision.DISABLED
    assert detector.update(0.01, q, w, v, [400.0] * 4).decision == Decision.WAITING


@pytest.mark.parametrize('field,value', [
    ('control_period_s', 0.0), ('threshold_sigma', -1.0), ('failure_loss', 1.5),
    ('isolation_min_share', 1.0), ('slow_window_s', 0.015), ('gyroscopic_model', 'other'),
    ('friction_n_m_s', (0.0, 0.1)), ('dwell_s', math.nan), ('min_loss', 0.9)])
def test_bad_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FailureDetectorConfig(**{field: value})


def test_zero_disables():
    config = FailureDetectorConfig(slow_window_s=0.0, dwell_s=0.0, max_gap_s=0.0,
                                   rate_noise_sigma_rad_s=0.0, inertia_uncertainty=0.0)
    assert config.slow_window_periods == 0
    assert len(FailureDetector(config)._windows) == 1


def test_enums_to_string():
    assert str(Decision.FAILURE) == 'FAILURE' == decision_to_string(5)
    assert str(Cause.GAP) == 'GAP' == cause_to_string(3)
    assert decision_to_string(42) == 'UNKNOWN(42)' and cause_to_string(-1) == 'UNKNOWN(-1)'
