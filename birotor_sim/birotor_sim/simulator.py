"""
Plain-Python simulator of the quadrotor/birotor of Lippiello et al. (2014) (no ROS).

`Simulator` integrates the full model (1) with fixed-step RK4 (see birotor_sim.dynamics), in
odom (z up) / base_link (FLU) as docs/conventions.md says, with

* rotors: the command is clamped to [0, max_rotor_speed_rad_s]; an optional first-order lag
  (motor_time_constant_s, 0 = off as in the paper) and rate limit act on it; the applied speeds
  are the motor speeds after limits and lag;
* motor faults: from its onset a `MotorFault` scales that motor's thrust, drag torque and share
  of the rotor momentum h_r by its effectiveness (0 = propeller lost; the motor still spins).
  An onset between two physics steps splits that step, so a fault acts exactly from its onset;
* ground: a plane z = ground_height_m in odom touched by the base_link origin (no landing-gear
  geometry). Contact while descending records a `Touchdown` at the interpolated crossing, then
  the vehicle rests: z clamped, velocity and body rates zeroed, attitude kept as it was at the
  contact (not levelled). It lifts off when T R33 > m g at the start of a step;
* wind: a steady wind plus seeded gusts (birotor_sim.wind) in odom; the air friction
  (air_drag_coefficients_n_s_m, base_link axes, 0 = off as in the paper) acts on the velocity
  relative to the air, so without it the wind exerts no force;
* sensors: `measure()` returns ground truth plus seeded white Gaussian noise (`NoiseConfig`).

Time is kept as a whole number of physics steps, so time_s = steps * physics_dt_s exactly.
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
import math
from numbers import Integral
from typing import Any

import numpy as np

from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_node_kit.validation import (
    check_real,
    check_real_tuple,
    finite,
    finite_non_negative,
    from_mapping,
)
from birotor_sim import dynamics, wind
from birotor_sim.rotations import (
    euler_rpy_from_rotation_matrix,
    quat_from_euler_rpy,
    quat_from_rotation_vector_tuple,
    quat_multiply_tuple,
    quat_to_rotation_matrix,
)
from birotor_sim.vehicle import N_ROTORS, VehicleParams

__all__ = ['InitialState', 'MotorFault', 'NoiseConfig', 'SimConfig',
           'Simulator', 'State', 'Touchdown']

_NON_NEG = 'a finite number >= 0'


@dataclass(frozen=True)
class NoiseConfig:
    """
    Variances of the white Gaussian measurement noise of `Simulator.measure()` (0 = exact).

    Position and velocity noise are added per odom axis, orientation noise is a small rotation
    about each body axis, angular-velocity noise per body axis.
    """

    position_variance_m2: float = 0.0
    velocity_variance_m2_s2: float = 0.0
    orientation_variance_rad2: float = 0.0
    angular_velocity_variance_rad2_s2: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_real(f.name, getattr(self, f.name), _NON_NEG,
                                                        finite_non_negative))

    @classmethod
    def paper_case_b(cls) -> 'NoiseConfig':
        """Variances of the paper's case study B (Sec. IV-B)."""
        return cls(position_variance_m2=49e-6, velocity_variance_m2_s2=25e-4,
                   orientation_variance_rad2=3e-4, angular_velocity_variance_rad2_s2=2.7e-3)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> 'NoiseConfig':
        """Build from a dict; unknown keys raise ValueError naming the key."""
        return from_mapping(cls, data, 'noise')


MAX_PHYSICS_DT_S = 0.02


@dataclass(frozen=True)
class SimConfig:
    """
    Settings of a simulation run (not of the vehicle).

    physics_dt_s in (0, 0.02]; gyroscopic_model 'paper' or 'consistent' (conventions.md);
    motor_time_constant_s 0 (off) or >= physics_dt_s (RK4 stability of the lag);
    motor_rate_limit_rad_s2 > 0 (inf = off); seed an integer >= 0 for the sensor noise and
    the gusts. air_drag_coefficients_n_s_m: translational air friction per base_link axis
    (N s/m, >= 0, 0 = none as in the paper); wind_velocity_mps: steady wind in odom (m/s);
    wind_gust_std_mps: RMS gust speed per odom axis (m/s, >= 0); wind_gust_time_constant_s:
    the gusts' correlation time (s, > 0).
    """

    physics_dt_s: float = 0.001
    gyroscopic_model: GyroscopicModel = GyroscopicModel.PAPER
    motor_time_constant_s: float = 0.0
    motor_rate_limit_rad_s2: float = math.inf
    ground_enabled: bool = True
    ground_height_m: float = 0.0
    noise: NoiseConfig = NoiseConfig()
    seed: int = 0
    air_drag_coefficients_n_s_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_gust_std_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_gust_time_constant_s: float = 1.0

    def __post_init__(self) -> None:
        dt = check_real('physics_dt_s', self.physics_dt_s, f'in (0, {MAX_PHYSICS_DT_S}]',
                        lambda v: 0.0 < v <= MAX_PHYSICS_DT_S)
        object.__setattr__(self, 'physics_dt_s', dt)
        try:
            model = GyroscopicModel(self.gyroscopic_model)
        except ValueError:
            raise ValueError(
                f'gyroscopic_model must be one of {[m.value for m in GyroscopicModel]}, '
                f'got {self.gyroscopic_model!r}') from None
        object.__setattr__(self, 'gyroscopic_model', model)
        object.__setattr__(self, 'motor_time_constant_s', check_real(
            'motor_time_constant_s', self.motor_time_constant_s,
            f'0 (off) or a finite number >= physics_dt_s = {dt}',
            lambda v: v == 0.0 or (math.isfinite(v) and v >= dt)))
        object.__setattr__(self, 'motor_rate_limit_rad_s2', check_real(
            'motor_rate_limit_rad_s2', self.motor_rate_limit_rad_s2, '> 0 (inf = off)',
            lambda v: v > 0.0, allow_inf=True))
        if not isinstance(self.ground_enabled, bool):
            raise ValueError(f'ground_enabled must be a bool, got {self.ground_enabled!r}')
        object.__setattr__(self, 'ground_height_m', check_real(
            'ground_height_m', self.ground_height_m, 'a finite number', finite))
        if not isinstance(self.noise, NoiseConfig):
            raise ValueError(f'noise must be a NoiseConfig, got {self.noise!r}')
        if not isinstance(self.seed, Integral) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f'seed must be an integer >= 0, got {self.seed!r}')
        for name, valid, ok in (('air_drag_coefficients_n_s_m', _NON_NEG, finite_non_negative),
                                ('wind_velocity_mps', 'each finite', finite),
                                ('wind_gust_std_mps', _NON_NEG, finite_non_negative)):
            object.__setattr__(self, name, check_real_tuple(name, getattr(self, name), 3,
                                                            valid, ok))
        object.__setattr__(self, 'wind_gust_time_constant_s', check_real(
            'wind_gust_time_constant_s', self.wind_gust_time_constant_s, 'a finite number > 0',
            lambda v: math.isfinite(v) and v > 0.0))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> 'SimConfig':
        """Build from a dict (a nested `noise` dict is accepted); unknown keys -> ValueError."""
        data = dict(data)
        if isinstance(data.get('noise'), Mapping):
            data['noise'] = NoiseConfig.from_mapping(data['noise'])
        return from_mapping(cls, data, 'simulator')


@dataclass(frozen=True)
class InitialState:
    """
    Initial state of a run.

    Position and velocity in odom, ZYX (REP 103) attitude of base_link in odom, body (FLU)
    angular velocity, and rotor speeds of motors 1..4 (also the initial command). A position on
    the ground plane starts resting on it (velocity and rates must then be zero).
    """

    position_m: tuple[float, float, float] = (0.0, 0.0, 1.0)
    velocity_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    angular_velocity_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_speeds_rad_s: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name, n in (('position_m', 3), ('velocity_mps', 3), ('angular_velocity_rad_s', 3)):
            object.__setattr__(self, name, check_real_tuple(name, getattr(self, name), n,
                                                            'each finite', finite))
        for name in ('roll_rad', 'pitch_rad', 'yaw_rad'):
            object.__setattr__(self, name, check_real(name, getattr(self, name), 'finite',
                                                      finite))
        object.__setattr__(self, 'rotor_speeds_rad_s', check_real_tuple(
            'rotor_speeds_rad_s', self.rotor_speeds_rad_s, N_ROTORS, _NON_NEG,
            finite_non_negative))


@dataclass(frozen=True)
class MotorFault:
    """
    Loss of effectiveness of one motor from onset_time_s on.

    Motor 1..4 then delivers effectiveness (0..1) of its thrust, drag torque and rotor momentum
    (0 = propeller lost). A fault with a later onset on the same motor replaces it from then.
    """

    motor: int
    effectiveness: float
    onset_time_s: float

    def __post_init__(self) -> None:
        if not isinstance(self.motor, Integral) or isinstance(self.motor, bool) or not (
                1 <= self.motor <= N_ROTORS):
            raise ValueError(f'motor must be an integer in [1, {N_ROTORS}], got {self.motor!r}')
        object.__setattr__(self, 'motor', int(self.motor))
        object.__setattr__(self, 'effectiveness', check_real(
            'effectiveness', self.effectiveness, 'in [0, 1]', lambda v: 0.0 <= v <= 1.0))
        object.__setattr__(self, 'onset_time_s', check_real(
            'onset_time_s', self.onset_time_s, _NON_NEG, finite_non_negative))


@dataclass(frozen=True)
class Touchdown:
    """
    First contact with the ground plane after flight, at the interpolated crossing.

    vertical_speed_mps is the downward speed at impact (>= 0), tilt_rad the angle between body
    z and odom z, spin_rate_rad_s the magnitude of the body z rate; position_m in odom.
    """

    time_s: float
    position_m: tuple[float, float, float]
    vertical_speed_mps: float
    horizontal_speed_mps: float
    tilt_rad: float
    spin_rate_rad_s: float


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class State:
    """
    Vehicle state at time_s (arrays are read-only copies; compare them with numpy).

    position_m, velocity_mps: odom (3,); orientation_wxyz: unit quaternion of base_link in
    odom (4,); angular_velocity_rad_s: body FLU (3,); rotor_speeds_rad_s: applied, motor 1..4.
    """

    time_s: float
    position_m: np.ndarray
    velocity_mps: np.ndarray
    orientation_wxyz: np.ndarray
    angular_velocity_rad_s: np.ndarray
    rotor_speeds_rad_s: np.ndarray
    on_ground: bool

    def rotation_matrix(self) -> np.ndarray:
        """Rotation matrix (3, 3), base_link (FLU) vector -> odom vector."""
        return quat_to_rotation_matrix(self.orientation_wxyz)

    def velocity_body_mps(self) -> np.ndarray:
        """Linear velocity in base_link (FLU), as a nav_msgs/Odometry twist carries it (3,)."""
        return self.rotation_matrix().T @ self.velocity_mps

    def euler_rpy_rad(self) -> np.ndarray:
        """REP 103 ZYX angles (roll, pitch, yaw) in rad of base_link in odom (3,)."""
        return euler_rpy_from_rotation_matrix(self.rotation_matrix())


_GRID_TOL = 1e-9  # onsets and durations within this many steps of the grid are on it


class Simulator:
    """
    The vehicle, its rotors, faults, ground contact and sensors; see the module docstring.

    Construction compiles (or loads from numba's cache) the integrator, so the first
    `advance()` does not stall.
    """

    def __init__(self, vehicle: VehicleParams | None = None, config: SimConfig | None = None,
                 initial: InitialState | None = None) -> None:
        self.vehicle = VehicleParams() if vehicle is None else vehicle
        self.config = SimConfig() if config is None else config
        initial = InitialState() if initial is None else initial
        if not isinstance(self.vehicle, VehicleParams) or not isinstance(
                self.config, SimConfig) or not isinstance(initial, InitialState):
            raise ValueError('Simulator(vehicle: VehicleParams, config: SimConfig, '
                             'initial: InitialState)')
        w_max = self.vehicle.max_rotor_speed_rad_s
        if max(initial.rotor_speeds_rad_s) > w_max:
            raise ValueError(f'rotor_speeds_rad_s must be in [0, {w_max}] '
                             f'(max_rotor_speed_rad_s), got {initial.rotor_speeds_rad_s!r}')
        cfg = self.config
        self._dt = cfg.physics_dt_s
        self._prm, self._mix, self._hcoef = dynamics.pack_parameters(
            self.vehicle, cfg.gyroscopic_model, cfg.motor_time_constant_s,
            cfg.motor_rate_limit_rad_s2, cfg.ground_enabled, cfg.ground_height_m,
            cfg.air_drag_coefficients_n_s_m, cfg.wind_velocity_mps)
        self._gust = wind.gust_table(cfg.wind_gust_std_mps, cfg.wind_gust_time_constant_s,
                                     cfg.seed)

        x = np.zeros(dynamics.STATE_SIZE)
        x[0:3] = initial.position_m
        x[3:6] = initial.velocity_mps
        x[6:10] = quat_from_euler_rpy(initial.roll_rad, initial.pitch_rad, initial.yaw_rad)
        x[10:13] = initial.angular_velocity_rad_s
        x[13:17] = initial.rotor_speeds_rad_s
        if cfg.ground_enabled:
            z, zg = x[2], cfg.ground_height_m
            if z < zg - 1e-9:
                raise ValueError(f'position_m z = {z} must be >= ground_height_m = {zg}')
            if z <= zg + 1e-9:
                if np.any(x[3:6] != 0.0) or np.any(x[10:13] != 0.0):
                    raise ValueError('an initial state on the ground must have zero '
                                     'velocity_mps and angular_velocity_rad_s')
                x[2] = zg
                x[dynamics.IDX_ON_GROUND] = 1.0
        self._x = x
        self._step = 0
        self._cmd = np.array(initial.rotor_speeds_rad_s, dtype=float)
        self._saturated = np.zeros(N_ROTORS, dtype=bool)
        self._faults: list[MotorFault] = []
        self._fault_grid: list[tuple[int, float]] = []  # (step index, offset in s) per fault
        # the effectiveness after the last fault event, once computed (the integrator reads
        # it every control period; add_fault clears it)
        self._steady_effectiveness: np.ndarray | None = None
        self._touchdowns: list[Touchdown] = []
        self._rng = np.random.default_rng(cfg.seed)
        noise = cfg.noise
        self._sigma = np.sqrt([noise.position_variance_m2] * 3 + [noise.velocity_variance_m2_s2]
                              * 3 + [noise.orientation_variance_rad2] * 3
                              + [noise.angular_velocity_variance_rad2_s2] * 3)
        self._sigma_floats = tuple(self._sigma.tolist())  # (the per-period measurement's)
        self._td = np.zeros(dynamics.N_TOUCHDOWN)
        # compile (or load from the cache) now: a zero-step call
        dynamics.integrate(self._x, 0, self._dt, self._cmd, np.ones(N_ROTORS), self._prm,
                           self._mix, self._hcoef, self._td, 0.0, self._gust)

    # ----------------------------------------------------------------------- properties
    @property
    def time_s(self) -> float:
        """Simulated time in s (a whole number of physics steps)."""
        return self._step * self._dt

    @property
    def faults(self) -> tuple[MotorFault, ...]:
        """Faults added so far, in the order added."""
        return tuple(self._faults)

    @property
    def touchdown(self) -> Touchdown | None:
        """The first touchdown of the run, or None."""
        return self._touchdowns[0] if self._touchdowns else None

    @property
    def touchdowns(self) -> tuple[Touchdown, ...]:
        """Every touchdown of the run, in time order."""
        return tuple(self._touchdowns)

    @property
    def command_saturated(self) -> np.ndarray:
        """Per motor (4, bool): the last command was above max_rotor_speed_rad_s and clamped."""
        return self._saturated.copy()

    @property
    def rotor_command(self) -> np.ndarray:
        """The current (clamped) rotor command, rad/s, motor 1..4 (4,)."""
        return self._cmd.copy()

    # ------------------------------------------------------------------------- inputs
    def set_rotor_command(self, speeds: Sequence[float]) -> None:
        """
        Command the rotor speeds (rad/s, motor 1..4), held until the next command.

        Values above max_rotor_speed_rad_s are clamped (see command_saturated). A length other
        than 4, a NaN/inf or a negative value raises ValueError and changes nothing.
        """
        try:
            cmd = np.array(speeds, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f'rotor command must be 4 numbers, got {speeds!r}') from None
        if cmd.shape != (N_ROTORS,):
            raise ValueError(f'rotor command must have 4 entries (motor 1..4), got {speeds!r}')
        values = cmd.tolist()  # checked as floats: a fifth of numpy's cost on 4 values
        if not all(map(math.isfinite, values)) or min(values) < 0.0:
            raise ValueError(f'rotor command must be finite and >= 0 rad/s, got {speeds!r}')
        w_max = self.vehicle.max_rotor_speed_rad_s
        if max(values) > w_max:
            self._saturated = cmd > w_max
            self._cmd = np.minimum(cmd, w_max)
        else:
            self._saturated = np.zeros(N_ROTORS, dtype=bool)
            self._cmd = cmd

    def add_fault(self, fault: MotorFault) -> None:
        """Schedule a motor fault: it acts from fault.onset_time_s on (now if that is past)."""
        if not isinstance(fault, MotorFault):
            raise ValueError(f'add_fault expects a MotorFault, got {fault!r}')
        k_float = fault.onset_time_s / self._dt
        k = round(k_float)
        if abs(k_float - k) <= _GRID_TOL:
            grid = (k, 0.0)
        else:
            k = math.floor(k_float)
            grid = (k, fault.onset_time_s - k * self._dt)
        self._faults.append(fault)
        self._fault_grid.append(grid)
        self._steady_effectiveness = None

    def _effectiveness_at(self, step: int, offset_s: float) -> np.ndarray:
        """Effectiveness (4,) over [step * dt + offset_s, next event): latest onset wins.

        Not to be modified: after the last fault event the same array is returned each time.
        """
        steady = not self._fault_grid or (step, offset_s) >= max(self._fault_grid)
        if steady and self._steady_effectiveness is not None:
            return self._steady_effectiveness
        eff = np.ones(N_ROTORS)
        latest = [(-1, -1.0)] * N_ROTORS
        for fault, (k, off) in zip(self._faults, self._fault_grid, strict=True):
            if (k, off) <= (step, offset_s) and (k, off) >= latest[fault.motor - 1]:
                latest[fault.motor - 1] = (k, off)
                eff[fault.motor - 1] = fault.effectiveness
        if steady:  # (kept writable: numba compiles read-only arrays as another type)
            self._steady_effectiveness = eff
        return eff

    def effectiveness(self) -> np.ndarray:
        """Effectiveness of motors 1..4 at the current time (4,), 1 = healthy."""
        return self._effectiveness_at(self._step, 0.0).copy()

    # ----------------------------------------------------------------------- dynamics
    def advance(self, duration_s: float) -> list[Touchdown]:
        """
        Integrate for duration_s (a whole number of physics steps, tolerance 1e-9 s).

        Returns the touchdowns that happened during this call (usually none).
        """
        n = self._physics_steps(duration_s)
        new: list[Touchdown] = []
        k_end = self._step + n
        while self._step < k_end:
            k = self._step
            # next fault event strictly after the start of step k (grid point or inside a step)
            k_next = k_end
            for kf, off in self._fault_grid:
                if kf > k or (kf == k and off > 0.0):
                    k_next = min(k_next, kf)
            if k_next > k:
                self._run(k_next - k, self._dt, self._effectiveness_at(k, 0.0), k * self._dt,
                          new)
                self._step = k_next
                continue
            # step k holds one or more onsets: split it at them
            cuts = sorted({off for kf, off in self._fault_grid if kf == k and off > 0.0})
            start = 0.0
            for cut in cuts + [self._dt]:
                if cut > start:
                    self._run(1, cut - start, self._effectiveness_at(k, start),
                              k * self._dt + start, new)
                start = cut
            self._step = k + 1
        self._touchdowns.extend(new)
        return new

    def hold(self, duration_s: float) -> None:
        """
        Let duration_s pass with the vehicle held still in its state (no physics, no contact).

        A vehicle on a stand waiting for its flight software: the time runs (faults keep
        their onsets), the state and the rotor speeds do not change.
        """
        self._step += self._physics_steps(duration_s)

    def _physics_steps(self, duration_s: float) -> int:
        """Physics steps in duration_s (a whole number of them, tolerance 1e-9 s)."""
        try:
            duration = float(duration_s)
        except (TypeError, ValueError):
            raise ValueError(f'duration_s must be a number, got {duration_s!r}') from None
        n = round(duration / self._dt) if math.isfinite(duration) else -1
        if n < 0 or abs(n * self._dt - duration) > 1e-9:
            raise ValueError(f'duration_s must be >= 0 and a whole number of physics steps of '
                             f'{self._dt} s, got {duration_s!r}')
        return n

    def _run(self, n: int, h: float, eff: np.ndarray, t0: float, new: list[Touchdown]) -> None:
        """n steps of h from time t0, collecting touchdowns."""
        done = 0
        while done < n:
            t_call = t0 + done * h
            done += dynamics.integrate(self._x, n - done, h, self._cmd, eff, self._prm,
                                       self._mix, self._hcoef, self._td, t_call, self._gust)
            td = self._td
            if td[0] > 0.5:
                new.append(Touchdown(time_s=float(t_call + td[1]),
                                     position_m=(float(td[2]), float(td[3]), float(td[4])),
                                     vertical_speed_mps=float(td[5]),
                                     horizontal_speed_mps=float(td[6]),
                                     tilt_rad=float(td[7]), spin_rate_rad_s=float(td[8])))

    def wind_velocity_mps(self, time_s: float | None = None) -> np.ndarray:
        """The wind (odom, m/s, (3,)) at time_s (default now): steady wind plus gusts."""
        t = self.time_s if time_s is None else float(time_s)
        gust = np.zeros(3)
        dynamics.gust_velocity(t, self._gust, gust)
        return np.asarray(self.config.wind_velocity_mps) + gust

    # ------------------------------------------------------------------------ outputs
    def truth(self) -> State:
        """The ground-truth state now."""
        x = _read_only(self._x[0:17].copy())  # one copy; the fields are views of it
        return State(time_s=self.time_s, position_m=x[0:3], velocity_mps=x[3:6],
                     orientation_wxyz=x[6:10], angular_velocity_rad_s=x[10:13],
                     rotor_speeds_rad_s=x[13:17],
                     on_ground=bool(self._x[dynamics.IDX_ON_GROUND] > 0.5))

    def measure(self) -> State:
        """
        What the flight software sees: truth plus white Gaussian noise (NoiseConfig).

        Each call draws 12 standard normals from the seeded generator (position, velocity in
        odom; a rotation vector in body axes applied as q * exp(delta / 2); body rates), so a
        run is reproducible for a seed. Rotor speeds, time and on_ground are exact.
        """
        x = self._x
        n = [z * sigma for z, sigma in zip(self._rng.standard_normal(12).tolist(),
                                           self._sigma_floats, strict=True)]
        s = x[0:17].tolist()
        w, qx, qy, qz = quat_multiply_tuple(s[6:10], quat_from_rotation_vector_tuple(n[6:9]))
        norm = math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
        # one array holding every field (they are views of it): position, velocity,
        # orientation, angular velocity, rotor speeds, as in the state vector
        y = _read_only(np.array([
            *(s[i] + n[i] for i in range(6)), w / norm, qx / norm, qy / norm, qz / norm,
            *(s[10 + i] + n[9 + i] for i in range(3)), *s[13:17]]))
        return State(time_s=self.time_s, position_m=y[0:3], velocity_mps=y[3:6],
                     orientation_wxyz=y[6:10], angular_velocity_rad_s=y[10:13],
                     rotor_speeds_rad_s=y[13:17],
                     on_ground=bool(x[dynamics.IDX_ON_GROUND] > 0.5))
