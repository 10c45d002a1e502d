"""odometry_check.odometry_jump: the limit per period grows with the periods elapsed."""

import pytest

from birotor_control.odometry_check import odometry_jump

ZERO = (0.0, 0.0, 0.0)


def test_a_position_jump_is_refused_with_the_distance_and_the_limit():
    assert odometry_jump(1, (0.4, 0.0, 0.0), ZERO, 0.5) is None
    assert odometry_jump(1, (0.6, 0.0, 0.0), ZERO, 0.5) == (
        'position jumped 0.600 m in 1.0 period(s) (limit 0.500 m per period)')


@pytest.mark.parametrize(('periods', 'refused'), [(0, True), (1, True), (2, False)])
def test_the_allowed_jump_grows_with_the_periods_at_least_one(periods, refused):
    assert (odometry_jump(periods, (0.8, 0.0, 0.0), ZERO, 0.5) is not None) is refused


def test_the_velocity_is_checked_only_with_its_limit():
    assert odometry_jump(1, ZERO, ZERO, 0.5, (3.0, 0.0, 0.0), ZERO) is None
    assert odometry_jump(1, ZERO, ZERO, 0.5, (3.0, 0.0, 0.0), ZERO, 2.0).startswith(
        'velocity jumped 3.000 m/s')
