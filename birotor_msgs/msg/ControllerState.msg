# Diagnostic state of the active control law, published every control period: the quantities
# the paper plots in Figs. 4-6 (Lippiello, Ruggiero, Serra 2014).
# Position quantities are in `odom` (REP 103). Angle quantities of the law are in the PAPER's
# convention (ZYX Euler angles of the body FRD frame in the z-down world): phi = roll,
# theta = -pitch, psi = -yaw of base_link in odom, as in the paper's plots.
# Motor numbering is the paper's: 1 back (-x), 2 left (+y), 3 front (+x), 4 right (-y).

std_msgs/Header header

uint8 LAW_NONE = 0                 # no command (waiting for inputs, disarmed)
uint8 LAW_NOMINAL = 1              # four-rotor position controller
uint8 LAW_BIROTOR_PAPER = 2        # the paper's backstepping law
uint8 LAW_BIROTOR_LQR = 3          # the momentum-aware reduced-attitude law
uint8 law

uint8 AXIS_NONE = 0
uint8 AXIS_PITCH = 1               # motors 2, 4 off: pitch (theta) controlled
uint8 AXIS_ROLL = 2                # motors 1, 3 off: roll (phi) controlled (paper Remark 1)
uint8 controlled_axis

geometry_msgs/Vector3 position_error   # m, reference - measured, odom
float64 position_error_norm            # m
float64 desired_angle                  # rad, desired controlled angle (theta_d or phi_d), paper convention
float64 angle_error                    # rad, desired - measured controlled angle
float64 roll                           # rad, phi (paper), uncontrolled in the pitch variant
float64 pitch                          # rad, theta (paper)
float64 yaw_rate                       # rad/s, psi_dot (paper), uncontrolled for the birotor
float64 thrust                         # N, total commanded thrust u
float64 alpha                          # m/s^2, planar virtual input alpha, eq. (16); 0 under LAW_BIROTOR_LQR
float64 lyapunov_derivative            # paper's law: m^2/s, -k_v (e^T G)^2, Fig. 4(h); LQR: -x^T (Q + K^T R K) x / T (cost/s)
float64[4] rotor_speed_command         # rad/s, motor 1..4
bool[4] saturated                      # rotor command clamped at 0 or at the speed limit
bool any_saturated

uint8 INPUT_OK = 0
uint8 INPUT_ODOMETRY_STALE = 1         # holding the last valid command (bounded time)
uint8 INPUT_ODOMETRY_INVALID = 2       # non-finite or jumping odometry rejected
uint8 INPUT_SETPOINT_STALE = 3
uint8 input_status
float64 compute_time                   # s, wall time spent in the law this period
