# Flight mode of the fault-tolerant flight software, published by the mode manager.
# Published every control period (a heartbeat stamped with the time the mode applies from)
# with reliable, transient-local QoS, depth 100 (birotor_msgs_py/topics.py QOS_LATCHED_STREAM:
# at many times real time no period's mode is overwritten before every reader has it), so a
# late subscriber and a recording see it.
#
# Motor numbering is the paper's (Lippiello et al. 2014, Fig. 1): motors 1..4, motor 1 at the
# back (-x of base_link), 2 left (+y), 3 front (+x), 4 right (-y); opposite pairs 1-3 and 2-4.

std_msgs/Header header            # stamp: time (sim time in simulation) the mode applies from

uint8 MODE_NOMINAL = 0            # four rotors, nominal mission
uint8 MODE_FAILURE_DETECTED = 1   # a motor failure is detected: it and its opposite off, law switching
uint8 MODE_EMERGENCY_LANDING = 2  # birotor: opposite motor off, tracking the landing trajectory
uint8 MODE_LANDED = 3             # touchdown confirmed, motors still commanded by the law
uint8 MODE_DISARMED = 4           # all motors at zero
uint8 MODE_RECOVERY = 5           # birotor: righting the vehicle, holding the switch position
uint8 mode

uint8 MOTOR_NONE = 0
uint8 failed_motor                # 1..4, or MOTOR_NONE while no failure is known
bool[4] motors_off                # motors the controller must command to zero (index i = motor i+1)

uint8 REASON_STARTUP = 0              # initial mode
uint8 REASON_FAULT_DETECTED = 1       # the detector saw the injected fault (after the latency)
uint8 REASON_LAW_SWITCHED = 2         # opposite motor off, birotor law and landing plan active
uint8 REASON_TOUCHDOWN = 3            # touchdown reported by the simulator or seen in the state
uint8 REASON_DISARM_AFTER_LANDING = 4 # landed for the disarm delay
uint8 REASON_FAILSAFE_STALE_ODOMETRY = 5    # no odometry for the configured number of periods
uint8 REASON_FAILSAFE_INVALID_ODOMETRY = 6  # non-finite or implausibly jumping odometry
uint8 REASON_OPERATOR = 7             # requested at run time (service or topic)
uint8 REASON_RECOVERED = 8            # tilt, tilt rate and speed small: landing planned from here
uint8 REASON_RECOVERY_TIMEOUT = 9     # not recovered in time: landing planned from here anyway
uint8 reason                      # why the last transition happened
string detail                     # human-readable detail of the last transition
builtin_interfaces/Time transition_stamp  # when the last transition happened
