# Base of the false-alarm campaign: fault-free flight. The vehicle starts hovering 2 m up
# and flies through waypoints (the campaign draws them) rest-to-rest at the shortest legs the
# limits allow (segment_duration_s 0: 2 m/s, 3 m/s^2; the 20 deg tilt and the 15 % thrust
# margin bind on the steep legs), with the paper's case-B sensor noise. No propeller is lost
# and nobody announces one: every decision of the failure detector is a false alarm
# (summary false_alarms), and the mode manager acts on it as on a real loss. After the last
# waypoint it holds there until duration_s.
name: fault_free_flight
description: fault-free flight through waypoints at the fastest legs, case-B noise
vehicle_file: birotor_sim/config/pelican.yaml
duration_s: 90.0
lockstep: true
seed: 7
physics:
  physics_dt_s: 0.001
  control_period_s: 0.01
  gyroscopic_model: consistent
  ground_height_m: 0.0
noise: paper_case_b
initial:
  position_m: [0.0, 0.0, 2.0]
  rotor_speeds_rad_s: hover
mission:
  # 30 waypoints, the first the start; the campaign draws the other 29
  waypoints_m: [[0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [0.0, 0.0, 2.0]]
  segment_duration_s: 0.0   # the shortest within the limits
  dwell_s: 0.0
landing:
  point_m: [0.0, 0.0, 0.0]
  trajectory: plan
  duration_s: 0.0
limits:
  max_speed_mps: 2.0
  max_acceleration_mps2: 3.0
controller:
  emergency_law: momentum
mode_manager:
  # as in the unannounced demos: a detector decision switches to the birotor law (a false
  # alarm then lands the vehicle)
  faults_annunciated: false
success:
  landing_tolerance_m: 0.1
  max_touchdown_speed_mps: 0.3
