"""
Plain-Python trajectory planner of the birotor (no ROS imports outside planner_node.py).

Emergency-landing and nominal trajectories for the birotor of Lippiello, Ruggiero, Serra,
"Emergency Landing for a Quadrotor in Case of a Propeller Failure: A Backstepping Approach"
(IROS 2014), Sec. IV-B. Everything is in the world frame ``odom`` (z up, docs/conventions.md),
SI units.

Modules: ``trajectory`` (interface, chaining), ``polynomial`` (seventh-order segments),
``paths`` (line/arc paths with an arclength law), ``landing`` (limits, shortest duration,
emergency landing planner), ``mission`` (nominal waypoints), ``cases`` (the paper's cases).
"""
