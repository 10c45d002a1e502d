"""
The one conversion between REP 103 and the paper's frames (docs/conventions.md).

Topics and the simulator use ``odom`` (z up) and ``base_link`` (FLU); the controller core keeps
the frames of Lippiello, Ruggiero, Serra (2014): world z down, body FRD (x forward, y right,
z down). Both are obtained by a rotation of pi about x:

    paper world = Rx(pi) odom,   paper body = Rx(pi) base_link,   (x, y, z) -> (x, -y, -z),

so a rotation matrix maps as R_paper = Rx(pi) R_odom Rx(pi), and the ZYX Euler angles of the
paper's R_b = Rz(psi) Ry(theta) Rx(phi) are phi = roll, theta = -pitch, psi = -yaw.
"""

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike

_FLIP = np.array([1.0, -1.0, -1.0])  # diagonal of Rx(pi)
RX_PI = np.diag(_FLIP)


def cross3_floats(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """a x b of two 3-vectors, np.cross's arithmetic on their elements (the laws' per-period
    float arithmetic uses it as it is)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors as an array: np.cross's arithmetic, without its 20 us of axis
    handling."""
    return np.array(cross3_floats(a, b))


def _vector3(name: str, value: ArrayLike) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (3,):
        raise ValueError(f'{name} must have 3 components, got shape {array.shape}')
    if not np.isfinite(array).all():
        raise ValueError(f'{name} must be finite, got {array}')
    return array


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


def _floats3(name: str, value: ArrayLike) -> tuple[float, float, float]:
    """A finite 3-vector as Python floats (ValueError naming it otherwise): the conversions
    run every control period, where float arithmetic is several times cheaper than numpy's
    on 3-vectors."""
    try:
        x, y, z = (value.tolist() if isinstance(value, np.ndarray) else value)
        x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError):
        _vector3(name, value)  # raises with the shape
        raise
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f'{name} must be finite, got {np.array([x, y, z])}')
    return x, y, z


def _read_only(values: tuple[float, ...]) -> np.ndarray:
    """One read-only float array of values: a conversion's vectors are views of it (one
    array and one flag change per conversion instead of one per vector)."""
    array = np.array(values)
    array.setflags(write=False)
    return array


def vector_rep103_to_paper(vector: ArrayLike) -> np.ndarray:
    """A vector in odom (or base_link FLU) -> paper world (or body FRD): (x, -y, -z)."""
    return np.asarray(vector, dtype=float) * _FLIP


def vector_paper_to_rep103(vector: ArrayLike) -> np.ndarray:
    """A vector in paper world (or body FRD) -> odom (or base_link FLU); Rx(pi) is involutive."""
    return np.asarray(vector, dtype=float) * _FLIP


def rotation_from_quaternion_wxyz(quaternion_wxyz: ArrayLike) -> np.ndarray:
    """Rotation matrix of a (normalised here) quaternion (w, x, y, z): body -> world."""
    q = np.asarray(quaternion_wxyz, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise ValueError(f'orientation_wxyz must be 4 finite numbers, got {q}')
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:
        raise ValueError('orientation_wxyz has zero norm')
    w, x, y, z = q / norm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quaternion_wxyz_from_rotation(R: ArrayLike) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def rotation_paper_from_odom(R_odom: ArrayLike) -> np.ndarray:
    """R_paper = Rx(pi) R_odom Rx(pi): FRD -> paper world, from FLU -> odom."""
    return RX_PI @ np.asarray(R_odom, dtype=float) @ RX_PI


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """The paper's R_b(eta) = Rz(psi) Ry(theta) Rx(phi) (Sec. II)."""
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_th, s_th = math.cos(theta), math.sin(theta)
    c_psi, s_psi = math.cos(psi), math.sin(psi)
    return np.array([
        [c_th * c_psi, s_phi * s_th * c_psi - c_phi * s_psi, c_phi * s_th * c_psi + s_phi * s_psi],
        [c_th * s_psi, s_phi * s_th * s_psi + c_phi * c_psi, c_phi * s_th * s_psi - s_phi * c_psi],
        [-s_th, s_phi * c_th, c_phi * c_th],
    ])


def euler_zyx_from_rotation(R: ArrayLike) -> np.ndarray:
    """(phi, theta, psi) with R = Rz(psi) Ry(theta) Rx(phi), theta in [-pi/2, pi/2]."""
    R = np.asarray(R, dtype=float)
    phi = math.atan2(R[2, 1], R[2, 2])
    theta = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    psi = math.atan2(R[1, 0], R[0, 0])
    return np.array([phi, theta, psi])


def euler_rate_matrix(eta: ArrayLike) -> np.ndarray:
    """The paper's Q(eta): omega_body = Q(eta) eta_dot (Sec. II)."""
    phi, theta = float(eta[0]), float(eta[1])
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_th, s_th = math.cos(theta), math.sin(theta)
    return np.array([
        [1.0, 0.0, -s_th],
        [0.0, c_phi, c_th * s_phi],
        [0.0, -s_phi, c_th * c_phi],
    ])


def euler_rate_matrix_inverse(eta: ArrayLike) -> np.ndarray:
    """Q(eta)^-1 (defined for theta != +-pi/2)."""
    phi, theta = float(eta[0]), float(eta[1])
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_th, s_th = math.cos(theta), math.sin(theta)
    if abs(c_th) < 1e-9:
        raise ValueError("theta = +-pi/2: Q(eta) is singular (outside the paper's Q)")
    t_th = s_th / c_th
    return np.array([
        [1.0, s_phi * t_th, c_phi * t_th],
        [0.0, c_phi, -s_phi],
        [0.0, s_phi / c_th, c_phi / c_th],
    ])


@dataclass(frozen=True)
class PaperState:
    """
    The vehicle state in the paper's frames (read-only arrays).

    p [m], p_dot [m/s]: position and velocity in the paper world (z down).
    eta [rad]: (phi, theta, psi) ZYX Euler angles of R_b; eta_dot [rad/s] their rates.
    omega_body [rad/s]: angular velocity in body FRD, = Q(eta) eta_dot.
    R: R_b(eta), body FRD -> paper world.
    """

    p: np.ndarray
    p_dot: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    omega_body: np.ndarray
    R: np.ndarray

    def __post_init__(self) -> None:
        for name in ('p', 'p_dot', 'eta', 'eta_dot', 'omega_body'):
            object.__setattr__(self, name, _frozen(np.asarray(getattr(self, name), float)))
        object.__setattr__(self, 'R', _frozen(np.asarray(self.R, float).reshape(3, 3)))

    @classmethod
    def _of_frozen(cls, p: np.ndarray, p_dot: np.ndarray, eta: np.ndarray,
                   eta_dot: np.ndarray, omega_body: np.ndarray, R: np.ndarray,
                   finite: bool) -> 'PaperState':
        """A PaperState of arrays already float, shaped and read-only (no copies): the
        per-period conversion below builds them so, and knows whether they are finite."""
        state = object.__new__(cls)
        # the fields set at once in the instance's __dict__ (frozen: no __setattr__)
        state.__dict__.update(p=p, p_dot=p_dot, eta=eta, eta_dot=eta_dot,
                              omega_body=omega_body, R=R)
        if finite:
            state.__dict__['_finite'] = True
        return state

    def is_finite(self) -> bool:
        """True when every entry is finite."""
        if self.__dict__.get('_finite'):
            return True
        return bool(all(np.isfinite(getattr(self, name)).all()
                        for name in ('p', 'p_dot', 'eta', 'eta_dot', 'omega_body', 'R')))


@dataclass(frozen=True)
class PaperReference:
    """
    A reference point in the paper world (z down), read-only arrays.

    p_d [m], v_d [m/s], a_d [m/s^2], j_d [m/s^3].
    """

    p_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    j_d: np.ndarray

    def __post_init__(self) -> None:
        for name in ('p_d', 'v_d', 'a_d', 'j_d'):
            object.__setattr__(self, name, _frozen(np.asarray(getattr(self, name), float)))

    @classmethod
    def _of_frozen(cls, p_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray,
                   j_d: np.ndarray) -> 'PaperReference':
        """A PaperReference of read-only float (3,) arrays, without copies."""
        reference = object.__new__(cls)
        # (finite: built from checked floats, negated)
        reference.__dict__.update(p_d=p_d, v_d=v_d, a_d=a_d, j_d=j_d, _finite=True)
        return reference

    def is_finite(self) -> bool:
        """True when every entry is finite."""
        if self.__dict__.get('_finite'):
            return True
        return bool(all(np.isfinite(getattr(self, name)).all()
                        for name in ('p_d', 'v_d', 'a_d', 'j_d')))


def paper_state_from_rep103(position_m: ArrayLike, velocity_mps_odom: ArrayLike,
                            orientation_wxyz: ArrayLike,
                            angular_velocity_flu_rad_s: ArrayLike) -> PaperState:
    """
    Convert a REP 103 state to the paper's frames.

    position_m, velocity_mps_odom: in odom (z up); orientation_wxyz: base_link in odom;
    angular_velocity_flu_rad_s: in base_link (FLU). Raises ValueError on non-finite input.
    """
    px, py, pz = _floats3('position_m', position_m)
    vx, vy, vz = _floats3('velocity_mps_odom', velocity_mps_odom)
    ox, oy, oz = _floats3('angular_velocity_flu_rad_s', angular_velocity_flu_rad_s)
    try:
        w, x, y, z = (orientation_wxyz.tolist() if isinstance(orientation_wxyz, np.ndarray)
                      else orientation_wxyz)
        w, x, y, z = float(w), float(x), float(y), float(z)
    except (TypeError, ValueError):
        w = x = y = z = math.nan
    if not all(map(math.isfinite, (w, x, y, z))):
        rotation_from_quaternion_wxyz(orientation_wxyz)  # raises with the message
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if norm < 1e-9:
        raise ValueError('orientation_wxyz has zero norm')
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    # R_paper = Rx(pi) R_odom Rx(pi): the entries of R_odom with rows and columns 2, 3 negated
    r00, r01, r02 = 1 - 2 * (y * y + z * z), -(2 * (x * y - w * z)), -(2 * (x * z + w * y))
    r10, r11, r12 = -(2 * (x * y + w * z)), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = -(2 * (x * z - w * y)), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    phi = math.atan2(r21, r22)
    theta = -math.asin(max(-1.0, min(1.0, r20)))
    psi = math.atan2(r10, r00)
    # omega_body (FRD) and eta_dot = Q(eta)^-1 omega_body
    wx, wy, wz = ox, -oy, -oz
    c_phi, s_phi = math.cos(phi), math.sin(phi)
    c_th, s_th = math.cos(theta), math.sin(theta)
    if abs(c_th) < 1e-9:
        raise ValueError("theta = +-pi/2: Q(eta) is singular (outside the paper's Q)")
    t_th = s_th / c_th
    rates = (wx + s_phi * t_th * wy + c_phi * t_th * wz, c_phi * wy - s_phi * wz,
             s_phi / c_th * wy + c_phi / c_th * wz)
    v = _read_only((px, -py, -pz, vx, -vy, -vz, phi, theta, psi, *rates, wx, wy, wz,
                    r00, r01, r02, r10, r11, r12, r20, r21, r22))
    return PaperState._of_frozen(v[0:3], v[3:6], v[6:9], v[9:12], v[12:15],
                                 v[15:24].reshape(3, 3), finite=all(map(math.isfinite, rates)))


def rep103_from_paper_state(state: PaperState) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
    """Inverse of paper_state_from_rep103: (position, velocity (odom), wxyz, omega (FLU))."""
    R_odom = RX_PI @ state.R @ RX_PI
    return (state.p * _FLIP, state.p_dot * _FLIP, quaternion_wxyz_from_rotation(R_odom),
            state.omega_body * _FLIP)


def paper_state_from_euler(p: ArrayLike, p_dot: ArrayLike, eta: ArrayLike,
                           eta_dot: ArrayLike) -> PaperState:
    """Build a PaperState directly in the paper's frames (tests, design-model simulation)."""
    eta = np.asarray(eta, dtype=float)
    eta_dot = np.asarray(eta_dot, dtype=float)
    return PaperState(p=p, p_dot=p_dot, eta=eta, eta_dot=eta_dot,
                      omega_body=euler_rate_matrix(eta) @ eta_dot, R=rotation_zyx(*eta))


def paper_reference_from_rep103(position: ArrayLike, velocity: ArrayLike,
                                acceleration: ArrayLike, jerk: ArrayLike) -> PaperReference:
    """A reference (position, velocity, acceleration, jerk) in odom -> paper world."""
    px, py, pz = _floats3('position', position)
    vx, vy, vz = _floats3('velocity', velocity)
    ax, ay, az = _floats3('acceleration', acceleration)
    jx, jy, jz = _floats3('jerk', jerk)
    v = _read_only((px, -py, -pz, vx, -vy, -vz, ax, -ay, -az, jx, -jy, -jz))
    return PaperReference._of_frozen(v[0:3], v[3:6], v[6:9], v[9:12])


def hold_reference_paper(position_paper: ArrayLike) -> PaperReference:
    """A hover reference at a point of the paper world (zero derivatives)."""
    zero = np.zeros(3)
    return PaperReference(p_d=np.asarray(position_paper, float), v_d=zero, a_d=zero, j_d=zero)


def yaw_paper_from_odom(yaw_odom_rad: float) -> float:
    """psi_paper = -yaw (yaw of base_link in odom)."""
    return -float(yaw_odom_rad)


def yaw_odom_from_paper(psi_paper_rad: float) -> float:
    """yaw = -psi_paper."""
    return -float(psi_paper_rad)
