"""OdometrySample factories for the cores' unit tests (not installed with any package)."""

from __future__ import annotations

from collections.abc import Sequence

from birotor_msgs_py.samples import OdometrySample

#: base_link aligned with odom (w, x, y, z).
LEVEL = (1.0, 0.0, 0.0, 0.0)


def odometry_at(t_s: float, position_m: Sequence[float], velocity_mps: Sequence[float],
                orientation_wxyz: Sequence[float] = LEVEL,
                angular_velocity_rad_s: Sequence[float] = (0.0, 0.0, 0.0)) -> OdometrySample:
    """The sample stamped t_s (rounded to whole ns), level and not rotating unless given."""
    return OdometrySample(round(t_s * 1e9), position_m, velocity_mps, orientation_wxyz,
                          angular_velocity_rad_s)
