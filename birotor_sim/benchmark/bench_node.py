"""Benchmark of the simulator node in lock-step, driven by a trivial hover controller.

    python birotor_sim/benchmark/bench_node.py [--sim-time-s 30]

Starts `ros2 run birotor_sim simulator` (lock-step, four-rotor hover) as its own process and
answers every odometry message from this process with the four-rotor hover speeds. Prints the
steps per second and the real-time factor. Loopback discovery; the domain from the
environment. Prints numbers, asserts nothing.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import sys
import tempfile
import time

from nav_msgs.msg import Odometry
import rclpy
from std_msgs.msg import Float64MultiArray

from birotor_msgs_py import topics
from birotor_msgs_py.conversions import rotor_speed_message
from birotor_node_kit.processes import ChildProcess, executable_path, ros_arguments
from birotor_sim.vehicle import VehicleParams


def main() -> int:
    """Print the simulator node's lock-step rate against a trivial hover controller."""
    parser = argparse.ArgumentParser()
    parser.add_argument('--sim-time-s', type=float, default=30.0)
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    vehicle = VehicleParams()
    hover = vehicle.hover_rotor_speed_rad_s(4)
    log = tempfile.NamedTemporaryFile(prefix='bench_node_simulator_', suffix='.log', delete=False)
    sim = ChildProcess('simulator', [
        executable_path('birotor_sim', 'simulator'), *ros_arguments({
            'lockstep': True, 'wait_for_subscribers': 1, 'end_time_s': args.sim_time_s,
            'initial.position_m': [0.0, 0.0, 1.0],
            'initial.rotor_speeds_rad_s': [hover] * 4})], Path(log.name)).start()
    rclpy.init()
    node = rclpy.create_node('bench_hover_controller')
    command = rotor_speed_message([hover] * 4)
    publisher = node.create_publisher(Float64MultiArray, topics.ROTOR_SPEEDS_COMMAND,
                                      topics.QOS_STREAM)
    state = {'first': None, 'last_s': 0.0, 'steps': 0}

    def on_odometry(message: Odometry) -> None:
        now = time.perf_counter()
        if state['first'] is None:
            state['first'] = now
        state['last_s'] = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        state['steps'] += 1
        publisher.publish(command)

    node.create_subscription(Odometry, topics.ODOMETRY, on_odometry, topics.QOS_STREAM)
    deadline = time.monotonic() + 300.0
    try:
        while state['last_s'] < args.sim_time_s - 1e-9 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        wall = time.perf_counter() - (state['first'] or time.perf_counter())
    finally:
        sim.stop(signal.SIGINT, 20.0)
        os.unlink(log.name)
        node.destroy_node()
        rclpy.try_shutdown()
    steps = state['steps']
    print(f'simulator node, lock-step, trivial hover controller: {steps} steps of 10 ms in '
          f'{wall:.2f} s wall = {steps / wall:.0f} steps/s, real-time factor '
          f'{state["last_s"] / wall:.1f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
