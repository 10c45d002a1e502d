# One sample of the reference trajectory, in the world frame `odom` (REP 103, z up).
# Published by the planner every control period; header.stamp is the time the sample is for.

std_msgs/Header header             # frame_id: odom
geometry_msgs/Point position       # m
geometry_msgs/Vector3 velocity     # m/s
geometry_msgs/Vector3 acceleration # m/s^2
geometry_msgs/Vector3 jerk         # m/s^3
geometry_msgs/Vector3 snap         # m/s^4
float64 yaw                        # rad, REP 103 yaw of base_link; used only by the nominal (four-rotor) law

uint8 PHASE_NOMINAL = 0            # nominal mission
uint8 PHASE_EMERGENCY_LANDING = 1  # emergency landing trajectory
uint8 PHASE_HOLD = 2               # trajectory ended; holding its final point
uint8 PHASE_RECOVERY = 3           # recovery: holding the position of the switch, zero velocity
uint8 phase
uint32 plan_id                     # increments with every new plan
