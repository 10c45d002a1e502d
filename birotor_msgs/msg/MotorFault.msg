# A motor fault to apply in the simulator (published by the fault injector / mode manager).
# Motor numbering is the paper's: 1 back (-x), 2 left (+y), 3 front (+x), 4 right (-y) of base_link.

std_msgs/Header header
uint8 motor                        # 1..4
float64 effectiveness              # 0..1: fraction of thrust and drag torque left (0 = propeller lost)
builtin_interfaces/Time onset      # fault applies from this time on (sim time in simulation)
