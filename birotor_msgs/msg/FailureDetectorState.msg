# State of the propeller-loss detector, published by the mode manager once per control period
# (birotor_control/failure_detector.py). The detector compares the measured angular (and
# vertical) acceleration with the one model (3) of Lippiello et al. (2014) predicts for the
# commanded rotor speeds, and names the motor whose loss explains the residual.
# Motor numbering is the paper's: 1 back (-x of base_link), 2 left (+y), 3 front (+x),
# 4 right (-y). Arrays of four: index i = motor i + 1.

std_msgs/Header header            # stamp: time of the odometry sample the detector decided on

uint8 DECISION_DISABLED = 0       # not running (disabled; on the ground; not in nominal flight)
uint8 DECISION_WAITING = 1        # filling its window (start, gap, invalid input)
uint8 DECISION_HEALTHY = 2        # no motor flagged
uint8 DECISION_SUSPECT = 3        # a motor flagged, dwell running
uint8 DECISION_PARTIAL_LOSS = 4   # latched: a partial loss (the nominal law goes on)
uint8 DECISION_FAILURE = 5        # latched: propeller lost (birotor switch when acting)
uint8 decision

uint8 CAUSE_NONE = 0
uint8 CAUSE_FAST_RESIDUAL = 1     # the one-period residual (complete losses)
uint8 CAUSE_SLOW_RESIDUAL = 2     # the slow-window residual (partial losses)
uint8 CAUSE_GAP = 3               # samples too far apart: filters and dwell reset
uint8 CAUSE_INVALID_INPUT = 4     # non-finite sample or no command: filters and dwell reset
uint8 CAUSE_INACTIVE = 5          # the model does not hold here (ground, birotor)
uint8 cause

bool acting                       # true: its decision switches the mode (faults not announced)
uint8 motor                       # latched motor 1..4, 0 while none
float64 effectiveness             # estimated effectiveness of the latched motor (1 = healthy)
builtin_interfaces/Time decision_stamp  # odometry time of the latch (0 before)
uint8 candidate_motor             # motor flagged now (0: none)
float64[4] residual               # roll, pitch, yaw acceleration (rad/s^2, base_link) and vertical acceleration (m/s^2, odom), one period
float64[4] loss_estimate          # estimated loss 1 - effectiveness of each motor (window shown)
float64[4] loss_sigma             # its standard deviation from the noise
float64[4] score                  # (loss - mismatch band) / sigma; flagged at >= the threshold
