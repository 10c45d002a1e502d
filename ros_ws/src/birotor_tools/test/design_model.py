"""
A small rigid-body model in the paper's frames (world z down, body FRD) for the tests.

    m p_ddot = m g e3 - u R e3                                   (2a)
    I w_dot = tau - w x I w - w x (h e3) - F_o w,  R_dot = R S(w)  (1b), (1c)

with u, tau from (3) and a rotor momentum h e3 (FRD) set by ``rotor_momentum_sign``:
h = sign * I_p * (sum of the active rotor speeds). sign +1 with motors 2, 4 off is the
paper's g_a (the rotors' momentum along the body's spin); sign -1 with motors 1, 3 off is its
mirror image (that birotor spins about -z_FRD), which no setting of birotor_sim offers. RK4 with
the attitude re-orthonormalised every step. Slow (pure Python); for a few short runs only.
"""

import math

import numpy as np

from birotor_control.allocation import wrench_from_squared_speeds
from birotor_control.frames import PaperState, euler_rate_matrix_inverse, euler_zyx_from_rotation
from birotor_control.params import ModelParams


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


class DesignModelSim:
    """p, v (paper world), R (FRD -> world), w (FRD); rotor speeds applied instantly."""

    def __init__(self, model: ModelParams, p, R, w, rotor_momentum_sign: float = 0.0,
                 friction=(0.0, 0.0, 7e-2), dt_s: float = 0.002) -> None:
        self.model = model
        self.p = np.array(p, float)
        self.v = np.zeros(3)
        self.R = np.array(R, float)
        self.w = np.array(w, float)
        self.sign = rotor_momentum_sign
        self.friction = np.array(friction, float)
        self.dt = dt_s
        self.speeds = np.zeros(4)
        self.I = np.array(model.inertia_kg_m2)

    def _deriv(self, v, R, w, u, tau, h):
        m, g = self.model.mass_kg, self.model.gravity_mps2
        acc = np.array([0.0, 0.0, g]) - (u / m) * R[:, 2]
        hv = np.array([0.0, 0.0, h])
        w_dot = (tau - np.cross(w, self.I * w) - np.cross(w, hv) - self.friction * w) / self.I
        return v, acc, R @ _skew(w), w_dot

    def advance(self, duration_s: float) -> None:
        """Integrate with the current rotor speeds held."""
        wrench = wrench_from_squared_speeds(self.model, self.speeds**2)
        u, tau = wrench[0], wrench[1:]
        h = self.sign * self.model.rotor_inertia_kg_m2 * float(np.sum(self.speeds))
        for _ in range(int(round(duration_s / self.dt))):
            x = (self.p, self.v, self.R, self.w)
            k1 = self._deriv(x[1], x[2], x[3], u, tau, h)
            x2 = [a + 0.5 * self.dt * d for a, d in zip(x, k1, strict=True)]
            k2 = self._deriv(x2[1], x2[2], x2[3], u, tau, h)
            x3 = [a + 0.5 * self.dt * d for a, d in zip(x, k2, strict=True)]
            k3 = self._deriv(x3[1], x3[2], x3[3], u, tau, h)
            x4 = [a + self.dt * d for a, d in zip(x, k3, strict=True)]
            k4 = self._deriv(x4[1], x4[2], x4[3], u, tau, h)
            new = [a + self.dt / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
                   for a, d1, d2, d3, d4 in zip(x, k1, k2, k3, k4, strict=True)]
            U, _, Vt = np.linalg.svd(new[2])
            self.p, self.v, self.R, self.w = new[0], new[1], U @ Vt, new[3]

    def state(self) -> PaperState:
        """The exact state as a PaperState."""
        eta = euler_zyx_from_rotation(self.R)
        if abs(math.cos(eta[1])) < 1e-6:
            raise ValueError('design model: theta at +-pi/2')
        eta_dot = euler_rate_matrix_inverse(eta) @ self.w
        return PaperState(p=self.p, p_dot=self.v, eta=eta, eta_dot=eta_dot, omega_body=self.w,
                          R=self.R)


def run_design_model(failed_motor: int, rotor_momentum_sign: float, trajectory,
                     duration_s: float, start_paper, spin_frd_rad_s: float, gains=None,
                     model: ModelParams | None = None) -> dict:
    """Fly the birotor law on DesignModelSim along an odom trajectory; errors in m."""
    from birotor_control.birotor_law import BirotorController
    from birotor_control.frames import paper_reference_from_rep103
    from birotor_control.params import BirotorGains

    model = ModelParams() if model is None else model
    gains = BirotorGains() if gains is None else gains
    sim = DesignModelSim(model, start_paper, np.eye(3), (0.0, 0.0, spin_frd_rad_s),
                         rotor_momentum_sign)
    ctrl = BirotorController(model, gains, failed_motor)
    errors, uncontrolled, saturated = [], [], []
    k_unc = 1 if failed_motor in (1, 3) else 0
    for k in range(int(round(duration_s / gains.control_period_s))):
        point = trajectory.sample(k * gains.control_period_s)
        ref = paper_reference_from_rep103(point.position, point.velocity, point.acceleration,
                                          point.jerk)
        state = sim.state()
        out = ctrl.update(state, ref)
        errors.append(float(np.linalg.norm(ref.p_d - state.p)))
        uncontrolled.append(abs(float(state.eta[k_unc])))
        saturated.append(any(out.saturated))
        sim.speeds = np.array(out.rotor_speeds_rad_s)
        sim.advance(gains.control_period_s)
    return {'error_m': np.array(errors), 'uncontrolled_rad': np.array(uncontrolled),
            'saturated': np.array(saturated), 'final_p': sim.p.copy()}
