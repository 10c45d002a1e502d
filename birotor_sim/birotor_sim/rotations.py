"""
Unit-quaternion helpers (w, x, y, z; Hamilton product; body -> world).

Angles follow REP 103: roll, pitch, yaw are the ZYX Euler angles of base_link in odom,
R = Rz(yaw) Ry(pitch) Rx(roll), which is the matrix R_b(eta_b) printed in Sec. II of
Lippiello et al. (2014) (there for FRD in a z-down world, here for FLU in odom).
"""

from collections.abc import Sequence
import math

import numpy as np


def quat_from_euler_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll), shape (4,)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def quat_to_rotation_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z): body vector -> world vector."""
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


def euler_rpy_from_rotation_matrix(R: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw) in rad of R = Rz Ry Rx; pitch in [-pi/2, pi/2]."""
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def quat_multiply(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    return np.array(quat_multiply_tuple(a, b))


def quat_multiply_tuple(a: Sequence[float], b: Sequence[float]
                        ) -> tuple[float, float, float, float]:
    """quat_multiply as floats (the measurement runs it every control period, where float
    arithmetic is several times cheaper than numpy's on 4-vectors)."""
    aw, ax, ay, az = map(float, a)
    bw, bx, by, bz = map(float, b)
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_from_rotation_vector(v: Sequence[float]) -> np.ndarray:
    """Quaternion exp(v / 2) of a rotation by |v| rad about v (any frame), shape (4,)."""
    return np.array(quat_from_rotation_vector_tuple(v))


def quat_from_rotation_vector_tuple(v: Sequence[float]) -> tuple[float, float, float, float]:
    """quat_from_rotation_vector as floats (for the per-period measurement)."""
    vx, vy, vz = map(float, v)
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    if angle < 1e-12:
        return (1.0, 0.5 * vx, 0.5 * vy, 0.5 * vz)
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), s * vx, s * vy, s * vz)


def rotation_vector_from_quat(q: Sequence[float]) -> np.ndarray:
    """Rotation vector (axis * angle, angle in [0, pi]) of a unit quaternion, shape (3,)."""
    w, x, y, z = (float(c) for c in q)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return np.array([2.0 * x, 2.0 * y, 2.0 * z])
    angle = 2.0 * math.atan2(s, w)
    return np.array([x, y, z]) * (angle / s)
