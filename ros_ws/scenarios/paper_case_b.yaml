# The paper's case study B: case A with white noise on the measurements (variances as
# printed: position 49e-6, velocity 25e-4, orientation 3e-4, angular velocity 2.7e-3) and an
# initial roll and pitch of 4 deg when the fault-tolerant law switches on.
name: paper_case_b
description: the paper's case B, case A with sensor noise and 4 deg initial roll and pitch
duration_s: 32.0
seed: 11
physics:
  gyroscopic_model: paper
noise: paper_case_b
initial:
  position_m: [1.0, 1.0, 1.0]
  roll_rad: 0.0698
  pitch_rad: -0.0698      # 4 deg in the paper's frame (theta = -pitch of base_link)
  angular_velocity_rad_s: [0.0, 0.0, -3.0]
  rotor_speeds_rad_s: hover
start_mode: emergency_landing
initial_failed_motor: 2
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: case_b
  hold_s: 10.0
mode_manager:
  disarm_delay_s: 10.0
  max_position_jump_m: 0.5
success:
  landing_tolerance_m: 0.1
  max_touchdown_speed_mps: 0.3
