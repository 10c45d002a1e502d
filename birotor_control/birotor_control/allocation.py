"""
Rotor allocation: the paper's (3) and its birotor forms (4), inverted and clamped.

Torques are in body FRD (the paper's tau_phi, tau_theta, tau_psi); motor numbering and spin as
in docs/conventions.md (array index i holds motor i + 1).
"""

import math

import numpy as np
from numpy.typing import ArrayLike

from birotor_control.params import ModelParams


def allocation_matrix(model: ModelParams) -> np.ndarray:
    """
    The 4x4 matrix of (3): [u, tau_phi, tau_theta, tau_psi] = A [w1^2, w2^2, w3^2, w4^2].

    u = rho (w1^2 + w2^2 + w3^2 + w4^2), tau_phi = l rho (w2^2 - w4^2),
    tau_theta = l rho (w3^2 - w1^2), tau_psi = c (w1^2 - w2^2 + w3^2 - w4^2).
    """
    rho, lr, c = model.thrust_coefficient, model.arm_length_m * model.thrust_coefficient, \
        model.drag_torque_coefficient
    return np.array([
        [rho, rho, rho, rho],
        [0.0, lr, 0.0, -lr],
        [-lr, 0.0, lr, 0.0],
        [c, -c, c, -c],
    ])


def wrench_from_squared_speeds(model: ModelParams, squared_speeds: ArrayLike) -> np.ndarray:
    """(3): [u, tau_phi, tau_theta, tau_psi] from the squared speeds of motors 1..4."""
    return allocation_matrix(model) @ np.asarray(squared_speeds, dtype=float)


def quadrotor_squared_speeds(model: ModelParams, thrust_n: float,
                             torque_frd_n_m: ArrayLike) -> np.ndarray:
    """(3) inverted in closed form (unclamped squared speeds of motors 1..4)."""
    tau_phi, tau_theta, tau_psi = (float(v) for v in torque_frd_n_m)
    return np.array(quadrotor_squared_speed_tuple(model, thrust_n, tau_phi, tau_theta, tau_psi))


def quadrotor_squared_speed_tuple(model: ModelParams, thrust_n: float, tau_phi: float,
                                  tau_theta: float, tau_psi: float
                                  ) -> tuple[float, float, float, float]:
    """quadrotor_squared_speeds as floats (the laws call it every control period, where float
    arithmetic is several times cheaper than numpy's on 4-vectors)."""
    rho, arm, c = model.thrust_coefficient, model.arm_length_m, model.drag_torque_coefficient
    s = thrust_n / rho              # w1^2 + w2^2 + w3^2 + w4^2
    d13 = tau_theta / (arm * rho)   # w3^2 - w1^2
    d24 = tau_phi / (arm * rho)     # w2^2 - w4^2
    y = tau_psi / c               # (w1^2 + w3^2) - (w2^2 + w4^2)
    s13 = 0.5 * (s + y)
    s24 = 0.5 * (s - y)
    return (0.5 * (s13 - d13), 0.5 * (s24 + d24), 0.5 * (s13 + d13), 0.5 * (s24 - d24))


# The active pair of each birotor: (motor whose w^2 adds to the controlled torque,
# motor whose w^2 subtracts), 1-based. Pitch (2, 4 off): tau_theta = l rho (w3^2 - w1^2) (4c).
# Roll (1, 3 off): tau_phi = l rho (w2^2 - w4^2) (the (3b) row, Remark 1).
PITCH_PAIR = (3, 1)
ROLL_PAIR = (2, 4)


def birotor_squared_speeds(model: ModelParams, pair: tuple[int, int], thrust_n: float,
                           tau_controlled_n_m: float) -> np.ndarray:
    """
    (4a), (4c) (or the roll analogue) inverted: unclamped squared speeds of motors 1..4.

    u = rho (w_plus^2 + w_minus^2), tau = l rho (w_plus^2 - w_minus^2); the motors not in the
    pair are exactly 0.
    """
    return np.array(birotor_squared_speed_tuple(model, pair, thrust_n, tau_controlled_n_m))


def birotor_squared_speed_tuple(model: ModelParams, pair: tuple[int, int], thrust_n: float,
                                tau_controlled_n_m: float) -> tuple[float, ...]:
    """birotor_squared_speeds as floats (for the per-period laws)."""
    rho, arm = model.thrust_coefficient, model.arm_length_m
    total = thrust_n / rho
    diff = tau_controlled_n_m / (arm * rho)
    out = [0.0, 0.0, 0.0, 0.0]
    out[pair[0] - 1] = 0.5 * (total + diff)
    out[pair[1] - 1] = 0.5 * (total - diff)
    return tuple(out)


def clamp_squared_speeds(model: ModelParams, squared_speeds: ArrayLike,
                         off_motors: tuple[int, ...] = ()) -> tuple[np.ndarray, tuple[bool, ...]]:
    """
    Clamp w_i^2 to [0, w_max^2] and take square roots.

    Returns (rotor speeds [rad/s], motors 1..4; saturated flags per motor). Motors listed in
    off_motors (1-based) are exactly 0 and never flagged.
    """
    w_max_sq = model.max_rotor_speed_sq
    values = (squared_speeds.tolist() if isinstance(squared_speeds, np.ndarray)
              else [float(v) for v in squared_speeds])
    speeds = [0.0, 0.0, 0.0, 0.0]
    saturated = [False] * 4
    for i, w_sq in enumerate(values):
        if (i + 1) in off_motors:
            continue
        if w_sq < 0.0:
            saturated[i] = True
            w_sq = 0.0
        elif w_sq > w_max_sq:
            saturated[i] = True
            w_sq = w_max_sq
        speeds[i] = math.sqrt(w_sq)
    return np.array(speeds), tuple(saturated)


def desaturated_quadrotor_squared_speeds(model: ModelParams, thrust_n: float,
                                         torque_frd_n_m: ArrayLike) -> np.ndarray:
    """
    (3) inverted with priorities when a rotor would leave [0, w_max^2], after PX4's
    ControlAllocationSequentialDesaturation (roll and pitch first, then yaw, the thrust
    giving way to both).

    1. roll, pitch and thrust: w^2 = b. If b leaves the range, the same squared speed c is
       added to every rotor (thrust changes, roll/pitch/yaw torques do not), c the value
       nearest 0 in [-min b, w_max^2 - max b]; if that interval is empty (roll/pitch alone
       need more than the range), the roll/pitch part is scaled down until it fits.
    2. yaw: w^2 = b + c + k y, y the squared speeds of the yaw torque alone, k in [0, 1] the
       largest that keeps every rotor in range (yaw is given up first: it is the weakest
       axis, c / (l rho) ~ 1/20 of roll/pitch, and the least needed to stay upright).

    Returns squared speeds of motors 1..4 within [0, w_max^2] (up to rounding; clamp after).
    """
    tau_phi, tau_theta, tau_psi = (float(v) for v in torque_frd_n_m)
    return np.array(desaturated_squared_speed_tuple(model, thrust_n, tau_phi, tau_theta,
                                                    tau_psi))


def desaturated_squared_speed_tuple(model: ModelParams, thrust_n: float, tau_phi: float,
                                    tau_theta: float, tau_psi: float) -> tuple[float, ...]:
    """desaturated_quadrotor_squared_speeds as floats (for the per-period laws)."""
    w2max = model.max_rotor_speed_sq
    tilt = quadrotor_squared_speed_tuple(model, 0.0, tau_phi, tau_theta, 0.0)
    collective = thrust_n / (4.0 * model.thrust_coefficient)
    spread = max(tilt) - min(tilt)
    if spread > w2max:
        scale = w2max / spread
        tilt = tuple(t * scale for t in tilt)
    base = [t + collective for t in tilt]
    low, high = -min(base), w2max - max(base)
    shift = min(max(0.0, low), high)
    base = [b + shift for b in base]
    yaw = quadrotor_squared_speed_tuple(model, 0.0, 0.0, 0.0, tau_psi)
    k = 1.0
    for b, y in zip(base, yaw, strict=True):
        if y > 0.0:
            k = min(k, (w2max - b) / y)
        elif y < 0.0:
            k = min(k, -b / y)
    k = max(0.0, k)
    return tuple(b + k * y for b, y in zip(base, yaw, strict=True))
