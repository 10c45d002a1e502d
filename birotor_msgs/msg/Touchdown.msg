# Touchdown event from the simulator's ground contact (latched: reliable, transient local).

std_msgs/Header header             # stamp: time of contact; frame_id: odom
geometry_msgs/Point position       # m, odom, at contact
float64 vertical_speed             # m/s, downward speed at impact (>= 0)
float64 horizontal_speed           # m/s at impact
float64 tilt                       # rad, angle between body z and world z at impact
float64 spin_rate                  # rad/s, |body z rate| at impact
