# The main demo (make demo): a quadrotor hovering 1.5 m above the ground flies to a second
# hover point, loses propeller 2 there. Nobody tells the flight software: its failure
# detector finds the loss in the measured body rates (about 20 ms), motor 4 is switched off
# too, the birotor law takes over and the landing is planned from the state of that moment
# to the origin of odom, on the ground. It lands and disarms. The paper's assumption (the
# failure announced after one period) is demo_inflight_failure_announced.yaml.
name: demo_inflight_failure
description: hover, fly 1.4 m, lose propeller 2 in hover, land as a birotor at the origin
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
  annunciated: false      # not announced: the failure detector must find it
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
