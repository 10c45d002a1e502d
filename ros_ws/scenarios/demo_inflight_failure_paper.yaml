# The main demo on the paper's world: the printed gyroscopic term of (1b) and the paper's
# backstepping law (see demo_inflight_failure.yaml for the physically consistent model).
# A quadrotor hovering 1.5 m above the ground flies to a second
# hover point, loses propeller 2 there, the failure is detected one control period later,
# motor 4 is switched off too, the birotor law takes over and the landing is planned from the
# state of that moment to the origin of odom, on the ground. It lands and disarms.
name: demo_inflight_failure_paper
description: the main demo on the paper's gyroscopic term with the paper's law
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 30.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  # The paper's printed gyroscopic term (1b). With the physically consistent sign the
  # paper's law diverges (docs/birotor_stability.md); see demo_inflight_failure_consistent.
  gyroscopic_model: paper
  ground_height_m: 0.0
noise: none
initial:
  position_m: [0.0, 0.0, 1.5]
  rotor_speeds_rad_s: hover
mission:
  waypoints_m: [[0.0, 0.0, 1.5], [1.0, 1.0, 1.5]]
  segment_duration_s: 4.0
  dwell_s: 1.0
fault:
  motor: 2
  effectiveness: 0.0      # propeller lost
  onset_time_s: 7.0
  annunciated: false      # not announced: the failure detector must find it
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: plan
  duration_s: 0.0         # the shortest within the limits
limits:
  max_speed_mps: 0.5
  max_acceleration_mps2: 0.5
controller:
  emergency_law: paper
success:
  landing_tolerance_m: 0.1
  max_touchdown_speed_mps: 0.3
