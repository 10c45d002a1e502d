# Motor 1 fails (the roll variant of Remark 1: motors 1 and 3 off, roll controlled), otherwise
# as the main demo. The paper's law cannot fly this on either simulator setting (the 1-3 pair
# spins with its rotor momentum opposing the body's in both, docs/birotor_stability.md), so
# this runs the momentum-aware LQR law on the consistent model.
name: demo_motor1_failure
description: propeller 1 lost in hover; motors 1 and 3 off, the roll variant (Remark 1)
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
  motor: 1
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
