"""
Vehicle dynamics simulator of a quadrotor/birotor (the full model of Lippiello et al. 2014).

Physics, motor faults, ground contact and sensors in plain Python (`vehicle`, `dynamics`,
`simulator`); the ROS node wraps them.
"""
