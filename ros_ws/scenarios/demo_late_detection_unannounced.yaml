# The late-detection demo's flight, unannounced: the quadrotor hovers 1.5 m above the ground
# and loses propeller 2; nobody tells the flight software. The mode manager's failure
# detector finds the loss in the measured body rates after its own latency (about 20 ms,
# against the 50 ms of demo_late_detection.yaml, which keeps the announced late detection
# as the recovery showcase), motors 2 and 4 are cut at the decision, the birotor law rights
# the vehicle in the RECOVERY mode while holding the position of the switch, and the landing
# is planned from the recovered state to the origin of odom, on the ground.
name: demo_late_detection_unannounced
description: propeller 2 lost in hover at 1.5 m, found by the detector, recovered, then landed
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 30.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  gyroscopic_model: consistent   # docs/conventions.md; the momentum-aware law flies it
  ground_height_m: 0.0
noise: none
initial:
  position_m: [0.0, 0.0, 1.5]
  rotor_speeds_rad_s: hover
mission:
  waypoints_m: [[0.0, 0.0, 1.5]]
fault:
  motor: 2
  effectiveness: 0.0      # propeller lost
  onset_time_s: 3.0
  annunciated: false      # not announced: the failure detector must find it
mode_manager:
  recovery.enabled: true  # RECOVERY: right the vehicle, then plan the landing from there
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
