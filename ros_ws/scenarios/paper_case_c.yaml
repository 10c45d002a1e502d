# The paper's case study C: a semicircle around an obstacle, then a vertical straight line
# to the landing point, then 5 s of steady state. The printed points p1 = (0.5, 0.5, 1),
# p2 = (0.5, 0.5, 0.5), p3 = (0.5, 0.5, 0) are collinear (the semicircle's diameter, with
# the obstacle at its centre p2) and the printed p3 already lies at the landing height, so
# the final line "towards the origin" could be neither vertical nor above the ground. Here
# the printed figure is kept and lifted by 1 m so that the final line is vertical, as the
# text says: p1 = (0.5, 0.5, 2), obstacle (0.5, 0.5, 1.5), p3 = (0.5, 0.5, 1), then down to
# the landing point (0.5, 0.5, 0). The semicircle bulges horizontally away from the origin.
name: paper_case_c
description: the paper's case C, semicircle around an obstacle then a vertical landing
duration_s: 52.0
seed: 1
physics:
  gyroscopic_model: paper
noise: none
initial:
  position_m: [0.5, 0.5, 2.0]
  angular_velocity_rad_s: [0.0, 0.0, -3.0]
  rotor_speeds_rad_s: hover
start_mode: emergency_landing
initial_failed_motor: 2
landing:
  point_m: [0.5, 0.5, 0.0]
  trajectory: case_c
  case_c_points_m: [[0.5, 0.5, 2.0], [0.5, 0.5, 1.5], [0.5, 0.5, 1.0]]
  case_c_bulge_direction: [0.7071067811865476, 0.7071067811865476, 0.0]
  hold_s: 5.0
mode_manager:
  disarm_delay_s: 5.0
success:
  landing_tolerance_m: 0.05
  max_touchdown_speed_mps: 0.2
