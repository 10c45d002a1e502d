"""
Equations of motion of the quadrotor/birotor: the full model (1) of Lippiello et al. (2014).

Everything here is in odom (z up) and base_link (FLU), as docs/conventions.md says; the paper's
z-down frames are not used. With x the state, the model is

* (1a) m p_ddot = -m g e3 + R(q) (0, 0, T) - R(q) D R(q)^T (p_dot - v_w), T from (3a)/(4a);
  the last term, translational air friction on the air-relative velocity (D = diag of
  air_drag_coefficients in base_link, v_w the wind in odom), is not in the paper's (1a) and is
  zero by default (the paper's footnote 2 notes that the air drag may be more complicated),
* (1b) I w_dot = tau - w x (I w) - w x h_r - F_o w, tau from (3b)-(3d)/(4b)-(4d); the
  paper's g_a is w x h_r with h_r set by `GyroscopicModel` (conventions.md),
* (1c) as quaternion kinematics q_dot = 1/2 q * (0, w) (body rates),
* motors: w_i_dot = clip((cmd_i - w_i) / tau_m, -r, r) when a first-order lag is on.

The reaction torque of a rotor's acceleration on the body (I_p w_i_dot about z) is left out,
as in the paper's (1b); only the thrust, the drag torque c w_i^2 and the gyroscopic coupling of
the rotors' angular momentum act on the body.

The integrator is one function, `integrate`, written as scalar float code so that numba can
compile it (`numba.njit(cache=True)`); without numba, or with NUMBA_DISABLE_JIT=1, the same code
runs as plain Python (about 100x slower). One call integrates many fixed RK4 steps, so the
Python overhead is paid once per control period, not once per physics step.

Wind: v_w(t) = steady wind + gusts, the gusts a sum of sinusoids per odom axis (rows of the
`gust` table: axis, amplitude, angular frequency, phase), evaluated at the start of each
physics step and held over it (see birotor_sim.wind for how the table is drawn).
"""

from collections.abc import Sequence
import math

import numpy as np

from birotor_node_kit.jit import jit as _jit
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_sim.vehicle import MOTOR_SPIN_DIRECTIONS, N_ROTORS, VehicleParams

# State vector layout (float64): odom position, odom velocity, quaternion (w, x, y, z) of
# base_link in odom, body (FLU) angular velocity, applied rotor speeds of motors 1..4, and a
# ground-contact flag (1.0 resting on the ground, 0.0 flying) that is not integrated.
IDX_POSITION = 0
IDX_VELOCITY = 3
IDX_QUATERNION = 6
IDX_ANGULAR_VELOCITY = 10
IDX_ROTOR_SPEEDS = 13
IDX_ON_GROUND = 17
N_DYNAMIC = 17
STATE_SIZE = 18

# Parameter vector layout of `integrate` / `derivative`.
P_MASS = 0
P_IX = 1
P_IY = 2
P_IZ = 3
P_GRAVITY = 4
P_FX = 5
P_FY = 6
P_FZ = 7
P_MOTOR_TAU = 8
P_MOTOR_RATE = 9
P_MAX_SPEED = 10
P_GROUND_ENABLED = 11
P_GROUND_HEIGHT = 12
P_DRAG_X = 13   # translational air friction, base_link (FLU) axes, N s/m
P_DRAG_Y = 14
P_DRAG_Z = 15
P_WIND_X = 16   # steady wind in odom, m/s
P_WIND_Y = 17
P_WIND_Z = 18
N_PARAMS = 19
#: Columns of the gust table: odom axis (0, 1, 2), amplitude m/s, angular frequency rad/s,
#: phase rad.
N_GUST_COLUMNS = 4

# Touchdown record written by `integrate`: flag, time from the call's start, position (3),
# downward speed, horizontal speed, tilt, |body z rate|.
N_TOUCHDOWN = 9


def gyroscopic_signs(model: GyroscopicModel | str) -> np.ndarray:
    """Signs s_i with h_r = I_p sum_i s_i e_i w_i e3_FLU for the chosen model, shape (4,)."""
    return np.array(GyroscopicModel(model).rotor_momentum_signs_flu())


def rotor_wrench(speeds: Sequence[float], effectiveness: Sequence[float],
                 vehicle: VehicleParams) -> tuple[float, np.ndarray]:
    """
    Total thrust (N, along +z_FLU) and torque (N m, base_link FLU, shape (3,)) of the rotors.

    Computed from the geometry of docs/conventions.md: rotor i at r_i pushes f_i = e_i rho_u w_i^2
    along +z_FLU, giving r_i x (0, 0, f_i), and its drag reacts with -spin_i e_i c w_i^2 about
    z_FLU. In FRD (tau_phi = tau_x, tau_theta = -tau_y, tau_psi = -tau_z) this is (3b)-(3d), and
    (4b)-(4d) with w2 = w4 = 0; the thrust is (3a)/(4a). e_i in [0, 1] is the effectiveness of
    motor i (1 healthy, 0 propeller lost). speeds in rad/s, motor 1..4.
    """
    w = np.asarray(speeds, dtype=float)
    e = np.asarray(effectiveness, dtype=float)
    if w.shape != (N_ROTORS,) or e.shape != (N_ROTORS,):
        raise ValueError('speeds and effectiveness must have 4 entries (motor 1..4)')
    forces = e * vehicle.thrust_coefficient * w * w
    torque = np.zeros(3)
    for r_i, f_i, e_i, w_i, spin in zip(vehicle.motor_positions_flu_m(), forces, e, w,
                                        MOTOR_SPIN_DIRECTIONS, strict=True):
        torque += np.cross(r_i, (0.0, 0.0, f_i))
        torque[2] -= spin * e_i * vehicle.drag_torque_coefficient * w_i * w_i
    return float(forces.sum()), torque


def rotor_momentum_flu(speeds: Sequence[float], effectiveness: Sequence[float],
                       vehicle: VehicleParams, model: GyroscopicModel | str) -> np.ndarray:
    """Angular momentum h_r (kg m^2/s, FLU, shape (3,)) of the rotors relative to the body."""
    w = np.asarray(speeds, dtype=float)
    e = np.asarray(effectiveness, dtype=float)
    hz = vehicle.rotor_inertia_kg_m2 * float(np.sum(gyroscopic_signs(model) * e * w))
    return np.array([0.0, 0.0, hz])


def mixer_matrix(vehicle: VehicleParams) -> np.ndarray:
    """
    Matrix M (4, 4) with (T, tau_x, tau_y, tau_z)_FLU = M @ (e_i w_i^2), from `rotor_wrench`.

    Column i is the wrench of motor i + 1 alone at unit squared speed, so the compiled kernel
    uses exactly the geometry of `rotor_wrench`.
    """
    mix = np.zeros((4, N_ROTORS))
    for i in range(N_ROTORS):
        unit = np.zeros(N_ROTORS)
        unit[i] = 1.0
        thrust, torque = rotor_wrench(unit, np.ones(N_ROTORS), vehicle)
        mix[0, i] = thrust
        mix[1:, i] = torque
    return mix


def pack_parameters(vehicle: VehicleParams, gyroscopic_model: GyroscopicModel | str,
                    motor_time_constant_s: float = 0.0,
                    motor_rate_limit_rad_s2: float = math.inf, ground_enabled: bool = False,
                    ground_height_m: float = 0.0,
                    air_drag_coefficients_n_s_m: Sequence[float] = (0.0, 0.0, 0.0),
                    wind_velocity_mps: Sequence[float] = (0.0, 0.0, 0.0),
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrays (params (N_PARAMS,), mixer (4, 4), gyroscopic coefficients I_p s_i (4,))."""
    prm = np.zeros(N_PARAMS)
    prm[P_MASS] = vehicle.mass_kg
    prm[P_IX:P_IZ + 1] = vehicle.inertia_kg_m2
    prm[P_GRAVITY] = vehicle.gravity_mps2
    prm[P_FX:P_FZ + 1] = vehicle.friction_coefficients
    prm[P_MOTOR_TAU] = motor_time_constant_s
    prm[P_MOTOR_RATE] = motor_rate_limit_rad_s2
    prm[P_MAX_SPEED] = vehicle.max_rotor_speed_rad_s
    prm[P_GROUND_ENABLED] = 1.0 if ground_enabled else 0.0
    prm[P_GROUND_HEIGHT] = ground_height_m
    prm[P_DRAG_X:P_DRAG_Z + 1] = air_drag_coefficients_n_s_m
    prm[P_WIND_X:P_WIND_Z + 1] = wind_velocity_mps
    hcoef = vehicle.rotor_inertia_kg_m2 * gyroscopic_signs(gyroscopic_model)
    return prm, mixer_matrix(vehicle), hcoef


@_jit
def derivative(x: np.ndarray, cmd: np.ndarray, eff: np.ndarray, prm: np.ndarray,
               mix: np.ndarray, hcoef: np.ndarray, out: np.ndarray, wx: float = 0.0,
               wy: float = 0.0, wz: float = 0.0) -> None:
    """
    Write dx/dt of the flying vehicle into out[0:17] (layout IDX_*), for (1a)-(1c).

    x: state (>= 17 entries); cmd: clamped rotor command (4, rad/s); eff: effectiveness (4);
    prm, mix, hcoef: from `pack_parameters`; (wx, wy, wz): the wind in odom (m/s) that the
    air friction acts against (only with non-zero prm[P_DRAG_*]). The rotor speeds x[13:17]
    are the applied speeds; their derivative is the first-order lag when prm[P_MOTOR_TAU] > 0
    and zero otherwise (then `integrate` holds them over a step).
    """
    w1 = x[13]
    w2 = x[14]
    w3 = x[15]
    w4 = x[16]
    f1 = eff[0] * w1 * w1
    f2 = eff[1] * w2 * w2
    f3 = eff[2] * w3 * w3
    f4 = eff[3] * w4 * w4
    # (3a)-(3d) in FLU, from the geometry (mixer_matrix)
    thrust = mix[0, 0] * f1 + mix[0, 1] * f2 + mix[0, 2] * f3 + mix[0, 3] * f4
    tx = mix[1, 0] * f1 + mix[1, 1] * f2 + mix[1, 2] * f3 + mix[1, 3] * f4
    ty = mix[2, 0] * f1 + mix[2, 1] * f2 + mix[2, 2] * f3 + mix[2, 3] * f4
    tz = mix[3, 0] * f1 + mix[3, 1] * f2 + mix[3, 2] * f3 + mix[3, 3] * f4
    # rotor angular momentum h_r = (0, 0, hz) in FLU, each rotor's share scaled by eff
    hz = (hcoef[0] * eff[0] * w1 + hcoef[1] * eff[1] * w2 + hcoef[2] * eff[2] * w3
          + hcoef[3] * eff[3] * w4)

    qw = x[6]
    qx = x[7]
    qy = x[8]
    qz = x[9]
    p = x[10]
    q = x[11]
    r = x[12]
    m = prm[P_MASS]
    ix = prm[P_IX]
    iy = prm[P_IY]
    iz = prm[P_IZ]

    # (1a): body z axis in odom is the third column of R(q)
    out[0] = x[3]
    out[1] = x[4]
    out[2] = x[5]
    out[3] = thrust * 2.0 * (qx * qz + qw * qy) / m
    out[4] = thrust * 2.0 * (qy * qz - qw * qx) / m
    out[5] = thrust * (1.0 - 2.0 * (qx * qx + qy * qy)) / m - prm[P_GRAVITY]
    dx = prm[P_DRAG_X]
    dy = prm[P_DRAG_Y]
    dz = prm[P_DRAG_Z]
    if dx != 0.0 or dy != 0.0 or dz != 0.0:
        # air friction -R D R^T (v - v_w): the air-relative velocity in base_link, scaled by
        # the body-axis coefficients, back to odom
        r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r12 = 2.0 * (qx * qy - qw * qz)
        r13 = 2.0 * (qx * qz + qw * qy)
        r21 = 2.0 * (qx * qy + qw * qz)
        r22 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r23 = 2.0 * (qy * qz - qw * qx)
        r31 = 2.0 * (qx * qz - qw * qy)
        r32 = 2.0 * (qy * qz + qw * qx)
        r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
        ax = x[3] - (prm[P_WIND_X] + wx)
        ay = x[4] - (prm[P_WIND_Y] + wy)
        az = x[5] - (prm[P_WIND_Z] + wz)
        bx = -dx * (r11 * ax + r21 * ay + r31 * az)
        by = -dy * (r12 * ax + r22 * ay + r32 * az)
        bz = -dz * (r13 * ax + r23 * ay + r33 * az)
        out[3] += (r11 * bx + r12 * by + r13 * bz) / m
        out[4] += (r21 * bx + r22 * by + r23 * bz) / m
        out[5] += (r31 * bx + r32 * by + r33 * bz) / m
    # (1c): q_dot = 1/2 q * (0, w)
    out[6] = 0.5 * (-qx * p - qy * q - qz * r)
    out[7] = 0.5 * (qw * p + qy * r - qz * q)
    out[8] = 0.5 * (qw * q - qx * r + qz * p)
    out[9] = 0.5 * (qw * r + qx * q - qy * p)
    # (1b): I w_dot = tau - w x (I w) - w x h_r - F_o w
    out[10] = (tx - (iz - iy) * q * r - q * hz - prm[P_FX] * p) / ix
    out[11] = (ty - (ix - iz) * p * r + p * hz - prm[P_FY] * q) / iy
    out[12] = (tz - (iy - ix) * p * q - prm[P_FZ] * r) / iz
    # motors: first-order lag with rate limit (or held over the step when tau = 0)
    tau = prm[P_MOTOR_TAU]
    rate = prm[P_MOTOR_RATE]
    for j in range(4):
        if tau > 0.0:
            d = (cmd[j] - x[13 + j]) / tau
            if d > rate:
                d = rate
            elif d < -rate:
                d = -rate
            out[13 + j] = d
        else:
            out[13 + j] = 0.0


@_jit
def _hermite(s: float, y0: float, y1: float, d0: float, d1: float) -> float:
    """Cubic Hermite interpolant at s in [0, 1] of end values y0, y1 and end slopes d0, d1."""
    s2 = s * s
    s3 = s2 * s
    return ((2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (s3 - 2.0 * s2 + s) * d0
            + (-2.0 * s3 + 3.0 * s2) * y1 + (s3 - s2) * d1)


@_jit
def gust_velocity(t: float, gust: np.ndarray, out: np.ndarray) -> None:
    """The gust velocity (odom, m/s) at time t [s] from the gust table into out (3)."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    for k in range(gust.shape[0]):
        out[int(gust[k, 0])] += gust[k, 1] * math.sin(gust[k, 2] * t + gust[k, 3])


_NO_GUSTS = np.zeros((0, N_GUST_COLUMNS))


@_jit
def integrate(x: np.ndarray, n_steps: int, h: float, cmd: np.ndarray, eff: np.ndarray,
              prm: np.ndarray, mix: np.ndarray, hcoef: np.ndarray, td: np.ndarray,
              t0: float = 0.0, gust: np.ndarray = _NO_GUSTS) -> int:
    """
    Advance the state x (STATE_SIZE, in place) by up to n_steps fixed RK4 steps of h seconds.

    cmd (4, rad/s, already clamped to [0, max]) and eff (4) are constant over the call; t0 is
    the time [s] at its start and gust the gust table (rows: axis, amplitude, angular
    frequency, phase), evaluated at each step's start and held over the step. Returns
    the number of steps taken: n_steps, or fewer when a step ended in a ground contact, which is
    then described in td (N_TOUCHDOWN; td[0] = 1.0) and the caller continues. Per step:

    * motors without lag (tau = 0) jump to the command, rate-limited by r h, at the step start
      and are held over the step; with lag they are integrated with the body;
    * the quaternion is renormalised and the applied speeds are kept in [0, max];
    * resting on the ground (x[17] = 1) the body keeps its pose with zero velocity and rates
      until the net vertical force T R33 - m g is upward at a step start (lift-off; a relative
      margin of 1e-9 keeps an exact hover command on the ground);
    * a step that ends below the ground plane is cut at the crossing (bisection on the cubic
      Hermite interpolant of z): the contact state is recorded and the body rests from there.
    """
    k1 = np.empty(N_DYNAMIC)
    k2 = np.empty(N_DYNAMIC)
    k3 = np.empty(N_DYNAMIC)
    k4 = np.empty(N_DYNAMIC)
    xt = np.empty(N_DYNAMIC)
    x0 = np.empty(N_DYNAMIC)
    wg = np.zeros(3)
    gusty = gust.shape[0] > 0
    td[0] = 0.0
    tau = prm[P_MOTOR_TAU]
    dw_max = prm[P_MOTOR_RATE] * h
    w_max = prm[P_MAX_SPEED]
    ground = prm[P_GROUND_ENABLED] > 0.5
    zg = prm[P_GROUND_HEIGHT]
    for i in range(n_steps):
        if tau <= 0.0:
            for j in range(4):
                d = cmd[j] - x[13 + j]
                if d > dw_max:
                    d = dw_max
                elif d < -dw_max:
                    d = -dw_max
                x[13 + j] += d
        resting = x[IDX_ON_GROUND] > 0.5
        if resting:
            thrust = 0.0
            for j in range(4):
                thrust += mix[0, j] * eff[j] * x[13 + j] * x[13 + j]
            r33 = 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8])
            # strictly upward, with a relative margin so that rounding of a hover command
            # (thrust = weight to the last bit) does not lift the vehicle off
            if thrust * r33 > prm[P_MASS] * prm[P_GRAVITY] * (1.0 + 1e-9):
                resting = False
                x[IDX_ON_GROUND] = 0.0
        for j in range(N_DYNAMIC):
            x0[j] = x[j]
        if gusty:
            gust_velocity(t0 + i * h, gust, wg)

        derivative(x, cmd, eff, prm, mix, hcoef, k1, wg[0], wg[1], wg[2])
        for j in range(N_DYNAMIC):
            xt[j] = x0[j] + 0.5 * h * k1[j]
        derivative(xt, cmd, eff, prm, mix, hcoef, k2, wg[0], wg[1], wg[2])
        for j in range(N_DYNAMIC):
            xt[j] = x0[j] + 0.5 * h * k2[j]
        derivative(xt, cmd, eff, prm, mix, hcoef, k3, wg[0], wg[1], wg[2])
        for j in range(N_DYNAMIC):
            xt[j] = x0[j] + h * k3[j]
        derivative(xt, cmd, eff, prm, mix, hcoef, k4, wg[0], wg[1], wg[2])
        for j in range(N_DYNAMIC):
            x[j] = x0[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

        nq = math.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
        for j in range(6, 10):
            x[j] /= nq
        for j in range(13, 17):
            if x[j] < 0.0:
                x[j] = 0.0
            elif x[j] > w_max:
                x[j] = w_max

        if resting:
            for j in range(13):
                x[j] = x0[j]
            continue
        if not ground or x[2] >= zg:
            continue

        # ground contact inside this step: find the crossing s in [0, 1) of z(s) = zg
        lo = 0.0
        hi = 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if _hermite(mid, x0[2], x[2], h * x0[5], h * x[5]) >= zg:
                lo = mid
            else:
                hi = mid
        s = lo
        px = _hermite(s, x0[0], x[0], h * x0[3], h * x[3])
        py = _hermite(s, x0[1], x[1], h * x0[4], h * x[4])
        vx = x0[3] + s * (x[3] - x0[3])
        vy = x0[4] + s * (x[4] - x0[4])
        vz = x0[5] + s * (x[5] - x0[5])
        wz = x0[12] + s * (x[12] - x0[12])
        sign = 1.0
        if x0[6] * x[6] + x0[7] * x[7] + x0[8] * x[8] + x0[9] * x[9] < 0.0:
            sign = -1.0
        nq = 0.0
        for j in range(6, 10):
            xt[j] = (1.0 - s) * x0[j] + s * sign * x[j]
            nq += xt[j] * xt[j]
        nq = math.sqrt(nq)
        for j in range(6, 10):
            x[j] = xt[j] / nq
        r13 = 2.0 * (x[7] * x[9] + x[6] * x[8])
        r23 = 2.0 * (x[8] * x[9] - x[6] * x[7])
        r33 = 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8])
        td[0] = 1.0
        td[1] = (i + s) * h
        td[2] = px
        td[3] = py
        td[4] = zg
        td[5] = max(-vz, 0.0)
        td[6] = math.sqrt(vx * vx + vy * vy)
        td[7] = math.atan2(math.sqrt(r13 * r13 + r23 * r23), r33)
        td[8] = abs(wz)
        x[0] = px
        x[1] = py
        x[2] = zg
        for j in range(3, 6):
            x[j] = 0.0
        for j in range(10, 13):
            x[j] = 0.0
        x[IDX_ON_GROUND] = 1.0
        return i + 1
    return n_steps


def state_derivative(state: Sequence[float], rotor_command: Sequence[float],
                     effectiveness: Sequence[float], vehicle: VehicleParams,
                     gyroscopic_model: GyroscopicModel | str = GyroscopicModel.PAPER,
                     motor_time_constant_s: float = 0.0,
                     motor_rate_limit_rad_s2: float = math.inf,
                     air_drag_coefficients_n_s_m: Sequence[float] = (0.0, 0.0, 0.0),
                     wind_velocity_mps: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """
    Time derivative (17,) of a flying state (17 or 18 entries, layout IDX_*) under (1), (3).

    Pure function around the kernel's `derivative` (the very code that `integrate` runs), for
    tests and analysis: d/dt of odom position, odom velocity, quaternion (w, x, y, z), body FLU
    rates and applied rotor speeds. rotor_command in rad/s is used only by the motor lag.
    """
    x = np.zeros(STATE_SIZE)
    s = np.asarray(state, dtype=float)
    x[:s.size] = s
    cmd = np.clip(np.asarray(rotor_command, dtype=float), 0.0, vehicle.max_rotor_speed_rad_s)
    prm, mix, hcoef = pack_parameters(vehicle, gyroscopic_model, motor_time_constant_s,
                                      motor_rate_limit_rad_s2,
                                      air_drag_coefficients_n_s_m=air_drag_coefficients_n_s_m,
                                      wind_velocity_mps=wind_velocity_mps)
    out = np.zeros(N_DYNAMIC)
    derivative(x, cmd, np.asarray(effectiveness, dtype=float), prm, mix, hcoef, out)
    return out
