# The main demo with the paper's assumption: the failure is announced to the flight software
# one control period after the onset (an oracle, "the failure has been already detected",
# Sec. I), motor 4 is switched off too, the birotor law takes over and the landing is planned
# from the state of that moment to the origin of odom, on the ground. The failure detector
# runs alongside and only monitors (its decision and latency are in the summary).
name: demo_inflight_failure_announced
description: the main demo with the failure announced after 10 ms (the paper's assumption)
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 30.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  # The physically consistent gyroscopic term (docs/conventions.md): the rotors' momentum
  # opposes the body's spin. The paper's law diverges on it (docs/birotor_stability.md), so
  # the demo flies the momentum-aware LQR law; demo_inflight_failure_paper.yaml is the same
  # flight on the paper's printed term (1b) with the paper's law.
  gyroscopic_model: consistent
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
  detection_latency_s: 0.01
  annunciated: true       # the flight software is told (the paper's assumption)
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: plan
  duration_s: 0.0         # the shortest within the limits
limits:
  max_speed_mps: 0.5
  max_acceleration_mps2: 0.5
controller:
  emergency_law: momentum
success:
  landing_tolerance_m: 0.1
  max_touchdown_speed_mps: 0.3
