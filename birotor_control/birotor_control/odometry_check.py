"""The plausibility check of an odometry sample against the last valid one, ROS-free.

The controller (controller_core.py) and the mode manager (mode_manager.py) both refuse an
odometry whose position (and, for the mode manager, velocity) moved more than a limit per
control period since the last valid sample: a reset of the estimator or a corrupted message
must not reach the law or the mode logic. The allowed change grows with the periods elapsed,
so a real motion after a gap is not refused.
"""

from __future__ import annotations

from collections.abc import Sequence
import math


def odometry_jump(periods: float, position_m: Sequence[float],
                  last_position_m: Sequence[float], max_position_jump_m: float,
                  velocity_mps: Sequence[float] | None = None,
                  last_velocity_mps: Sequence[float] | None = None,
                  max_velocity_jump_mps: float | None = None) -> str | None:
    """Why the sample is implausible, or None.

    periods: control periods since the last valid sample (at least 1 is used). position_m,
    velocity_mps: (3,) in odom, m and m/s; the velocity is checked when
    max_velocity_jump_mps is given. The limits are per control period.
    """
    periods = max(1.0, float(periods))
    dp = math.dist(position_m, last_position_m)
    if dp > max_position_jump_m * periods:
        return (f'position jumped {dp:.3f} m in {periods:.1f} period(s) '
                f'(limit {max_position_jump_m:.3f} m per period)')
    if max_velocity_jump_mps is not None:
        dv = math.dist(velocity_mps, last_velocity_mps)
        if dv > max_velocity_jump_mps * periods:
            return (f'velocity jumped {dv:.3f} m/s in {periods:.1f} period(s) '
                    f'(limit {max_velocity_jump_mps:.3f} m/s per period)')
    return None
