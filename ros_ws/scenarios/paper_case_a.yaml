# The paper's case study A (Sec. IV-B): already in emergency mode (motors 2 and 4 off) at
# (1, 1, 1) m with a yaw rate of 3 rad/s (the paper's frame: -3 rad/s about z of base_link),
# a rest-to-rest seventh-order diagonal descent to the origin in 20 s, then 10 s of steady
# state (the mode manager's disarm delay keeps the law flying on the ground for those 10 s).
# Positions are odom (z up): the paper's z-down numbers are read as heights.
name: paper_case_a
description: the paper's case A, diagonal emergency landing from (1, 1, 1) m in 20 s
duration_s: 32.0
seed: 1
physics:
  gyroscopic_model: paper
noise: none
initial:
  position_m: [1.0, 1.0, 1.0]
  angular_velocity_rad_s: [0.0, 0.0, -3.0]
  rotor_speeds_rad_s: hover
start_mode: emergency_landing
initial_failed_motor: 2
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: case_a
  hold_s: 10.0
mode_manager:
  disarm_delay_s: 10.0
success:
  landing_tolerance_m: 0.05
  max_touchdown_speed_mps: 0.2
