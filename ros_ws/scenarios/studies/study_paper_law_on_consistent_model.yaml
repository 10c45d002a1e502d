# A study, not a demo: the main demo's flight with the paper's backstepping law on the
# physically consistent gyroscopic term. The roll is not controlled and, with the rotors'
# momentum opposing the body's, not stiff either: it diverges about 1.4 s after the switch
# (docs/birotor_stability.md). The end-to-end tests run it and check that it does NOT land,
# so a change that hides the divergence is noticed. Not in `make scenarios`.
name: study_paper_law_on_consistent_model
description: the paper's law on the physically consistent gyroscopic term (expected to diverge)
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 30.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  # The paper's printed gyroscopic term (1b). With the physically consistent sign the
  # paper's law diverges (docs/birotor_stability.md); see demo_inflight_failure_consistent.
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
