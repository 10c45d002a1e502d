# The small default campaign (make campaign, 200 runs): the main demo with the failure at any
# moment of the mission (hover, the leg, the second hover), of any motor, detected 0-250 ms
# later.
name: demo_envelope
description: the main demo, failure time, motor and detection latency drawn
base: demo_inflight_failure
seed: 4
samples: 200
set:
  # the latency is what is drawn: the failure is announced after it (the base flies
  # unannounced, with the detector's own latency)
  fault.annunciated: true
vary:
  fault.onset_time_s: {uniform: [2.0, 10.0]}
  fault.motor: {choice: [1, 2, 3, 4]}
  fault.detection_latency_s: {uniform: [0.0, 0.25]}
