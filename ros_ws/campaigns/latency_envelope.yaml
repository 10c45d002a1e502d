# How late may the failure be detected, from which altitude and speed, per motor? The run
# starts at the failure (bases/failure_at_onset_state.yaml): the onset state is the initial
# state, the nominal law flies on with the propeller gone for the detection latency, then the
# birotor law lands. Read report/recovery_fault_detection_latency_s.png and the heat map of
# latency x motor.
name: latency_envelope
description: detection latency 0-300 ms x onset altitude x onset speed x motor
base: bases/failure_at_onset_state.yaml
seed: 1
samples: 2000
vary:
  fault.detection_latency_s: {uniform: [0.0, 0.3]}
  # start and hold at the same altitude (the onset altitude)
  initial.position_m[2], mission.waypoints_m[0][2]: {uniform: [0.7, 3.0]}
  initial.velocity_mps[0]: {uniform: [0.0, 1.0]}     # onset speed along x
  fault.motor: {choice: [1, 2, 3, 4]}
