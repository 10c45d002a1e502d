# Base of the campaigns that vary the state at the failure: the run starts at the moment the
# propeller is lost (fault onset at t = 0), so initial.* is the onset state (altitude,
# velocity, attitude, body rates), hovering with the nominal law on the mission's one
# waypoint. The failure is detected detection_latency_s later (the nominal law flies on with
# the propeller gone until then), motor 4 is switched off and the landing is planned from the
# state of that moment to the point below the start, on the ground.
name: failure_at_onset_state
description: propeller 2 lost at t = 0 from the initial (onset) state, landed as a birotor
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 30.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  gyroscopic_model: consistent
  ground_height_m: 0.0
noise: none
initial:
  position_m: [0.0, 0.0, 1.5]
  velocity_mps: [0.0, 0.0, 0.0]
  roll_rad: 0.0
  pitch_rad: 0.0
  angular_velocity_rad_s: [0.0, 0.0, 0.0]
  rotor_speeds_rad_s: hover
mission:
  waypoints_m: [[0.0, 0.0, 1.5]]
fault:
  motor: 2
  effectiveness: 0.0
  onset_time_s: 0.0
  detection_latency_s: 0.01
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: plan
  duration_s: 0.0
limits:
  max_speed_mps: 0.5
  max_acceleration_mps2: 0.5
controller:
  emergency_law: momentum
success:
  landing_tolerance_m: 0.1
  max_touchdown_speed_mps: 0.3
