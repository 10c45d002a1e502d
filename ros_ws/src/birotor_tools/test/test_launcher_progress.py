"""The launcher's progress line (no ROS): what it prints before and after the first inputs."""

from __future__ import annotations

from birotor_tools.run_monitor import progress_line


def test_before_any_input_the_line_says_dash_not_nan():
    line = progress_line(0.0, None, None, (0.0, 0.0, 0.0))
    assert 'nan' not in line
    assert line == '  t =    0.00 s  mode -                   distance to landing point      - m'


def test_with_mode_and_position_the_line_gives_the_distance_to_the_landing_point():
    line = progress_line(11.5, 2, (1.0, 2.0, 2.0), (1.0, 0.0, 0.0))
    assert line == ('  t =   11.50 s  mode EMERGENCY_LANDING   distance to landing point  2.828 m')
