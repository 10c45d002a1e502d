# Failure in forward flight: as the main demo, but propeller 2 is lost half-way along the leg,
# while the vehicle moves at its top speed; the landing is planned from that moving state.
# Motor 4 is switched off too and the birotor law (momentum-aware LQR, consistent model) lands
# the vehicle at the origin of odom, on the ground.
name: demo_forward_flight_failure
description: propeller 2 lost at 0.6 m/s in forward flight, landed as a birotor at the origin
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
  onset_time_s: 3.0       # mid-leg: the vehicle moves at ~0.6 m/s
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
