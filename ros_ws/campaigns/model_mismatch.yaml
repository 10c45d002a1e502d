# The main demo when the vehicle is not the controller's model: the simulator's mass, inertia
# and thrust coefficient differ from the vehicle file's (which the controller uses) by the
# drawn factors, the motors lag by 1-40 ms (the controller assumes none), and a steady wind of
# 0-3 m/s with light gusts blows through a translational air friction the controller does not
# model. Both laws, on both gyroscopic terms (the paper's law is known to diverge on the
# consistent one, docs/birotor_stability.md).
name: model_mismatch
description: mass +-10 %, inertia +-20 %, thrust coefficient +-5 %, motor lag, wind, both laws
base: demo_inflight_failure
seed: 3
samples: 250
set:
  # about the rotor drag of a 1 kg quadrotor (order of magnitude), per base_link axis
  physics.air_drag_coefficients_n_s_m: [0.3, 0.3, 0.1]
  wind: {velocity_mps: [0.0, 0.0, 0.0], gust_std_mps: [0.3, 0.3, 0.1],
         gust_time_constant_s: 2.0}
vary:
  mismatch.mass_factor: {uniform: [0.9, 1.1]}
  mismatch.inertia_factor: {uniform: [0.8, 1.2]}
  mismatch.thrust_coefficient_factor: {uniform: [0.95, 1.05]}
  # 0 (off) or >= the physics step of 1 ms, so 1-40 ms
  physics.motor_time_constant_s: {uniform: [0.001, 0.04]}
  wind.velocity_mps[0]: {uniform: [0.0, 3.0]}
  seed: {integers: [0, 2147483647]}
grid:
  controller.emergency_law: [paper, momentum]
  # the plant's gyroscopic term, and the momentum law's design model with it
  physics.gyroscopic_model, controller.momentum.gyroscopic_setting: [paper, consistent]
