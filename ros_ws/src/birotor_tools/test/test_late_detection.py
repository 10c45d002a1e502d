"""
A propeller lost and announced late, flown by the in-process engine with the flight
software's cores (birotor_tools.late_detection): the cells the landing must make, the
recovery phase and where the landing is planned from, and the aims.
"""

import math

import numpy as np
from odometry_samples import odometry_at
import pytest

from birotor_control.mode_manager import ModeManagerConfig, is_recovered
from birotor_tools.late_detection import fly_late_detection

_RECOVERY, _EMERGENCY_LANDING = 5, 2


@pytest.mark.parametrize('motor', [1, 2, 3, 4])
@pytest.mark.parametrize('start', ['hover', 'forward'])
def test_announced_50_ms_late_lands(start, motor):
    """The must-cells: hover 1.5 m and 1 m/s forward flight 2 m up, motors 1 to 4: within
    10 cm of the landing point at <= 0.3 m/s (the scenario's verdict)."""
    row, _run = fly_late_detection(0.05, start=start, motor=motor,
                                   height_m=1.5 if start == 'hover' else 2.0)
    assert row['landed'], row
    assert row['landing_error_m'] <= 0.1 and row['touchdown_speed_mps'] <= 0.3
    assert row['max_tilt_deg'] < 60.0 and row['recovery_end'] == 'RECOVERED'


def test_recovery_ends_and_the_landing_is_planned_from_the_recovered_state():
    row, run = fly_late_detection(0.05)
    data = run.run_data
    modes = [m for _t, m, _r, _d in data.modes]
    assert modes[:5] == [0, 1, _RECOVERY, _EMERGENCY_LANDING, 3]
    t_recovery = data.modes[2][0]
    t_planned = data.modes[3][0]
    config = ModeManagerConfig()
    assert t_planned - t_recovery >= config.recovery_dwell_s
    # the setpoints: the switch position held at zero velocity in RECOVERY, then the plan
    sp = data.setpoint
    holding = (sp['t'] >= t_recovery) & (sp['t'] < t_planned)
    assert holding.any() and np.all(sp['phase'][holding] == 3)
    held = sp['position'][holding]
    assert np.ptp(held, axis=0).max() == 0.0
    odom_t = data.odom['t']
    at_switch = data.odom['position'][np.searchsorted(odom_t, t_recovery - 0.02 - 1e-9)]
    np.testing.assert_allclose(held[0], at_switch, atol=1e-6)
    # the landing starts from the odometry the mode manager declared recovered on (the
    # heartbeat stamped s was decided on the odometry stamped s - 2 periods)
    k = int(np.searchsorted(odom_t, t_planned - 0.02 - 1e-9))
    first = np.searchsorted(sp['t'], t_planned - 1e-9)
    assert sp['phase'][first] == 1
    decided = data.odom['position'][k]
    landing_start = sp['position'][first]
    assert np.linalg.norm(landing_start - decided) < 0.02  # 2 periods into the plan
    q = data.odom['quaternion'][k]  # x, y, z, w
    trace = run.trace  # ground truth (no noise in this scenario: what the odometry says)
    rates = trace['angular_velocity_rad_s'][int(np.argmin(np.abs(trace['t'] - odom_t[k])))]
    sample = odometry_at(odom_t[k], tuple(decided), (0.0, 0.0, 0.0),
                         (q[3], q[0], q[1], q[2]), tuple(rates))
    assert is_recovered(sample, config)


def test_without_the_recovery_the_landing_from_the_tumble_misses():
    """Announced 150 ms late from 3 m: planned from the tumbling state the landing misses the
    point; planned after the recovery, it lands within tolerance."""
    without, _ = fly_late_detection(0.15, height_m=3.0, recovery=False)
    with_recovery, _ = fly_late_detection(0.15, height_m=3.0)
    assert not without['landed'] and without['landing_error_m'] > 0.1
    assert with_recovery['landed'], with_recovery
    assert math.isnan(without['time_to_recover_s'])


def test_aim_100_ms_late_from_3_m():
    row, _run = fly_late_detection(0.1, height_m=3.0)
    assert row['landed'], row


def test_aim_30_ms_late_with_10_ms_motor_lag():
    row, _run = fly_late_detection(0.03, motor_lag_s=0.01)
    assert row['landed'], row
