"""What the Foxglove bridge costs and how late its messages arrive. Prints numbers.

    python ros_ws/tools/bench_foxglove_bridge.py [--scenario FILE] [--messages N]

1. Latency: the bridge (its own process, port 0) serves an Odometry stream that this script
   publishes at 100 Hz with the wall time in its header stamp; a WebSocket client (the tests'
   client, the Foxglove protocol) subscribed to it decodes each message and subtracts the
   stamp from its arrival time: publisher -> DDS -> bridge -> SDK queue -> WebSocket ->
   client, as Foxglove sees it. With the default 20 ms batches and with each message taken
   on arrival (``batch_period_s`` 0).
2. CPU per step: the scenario (default paper case A) in lock-step with ``--foxglove``, a client
   subscribed to every topic and reading all along; the bridge's CPU time (the launcher's
   per-process line) divided by the control steps run. Then the same with no client (the
   bridge idle: it only watches the graph).

On the environment's ROS_DOMAIN_ID (loopback only). Timings on a shared machine are noisy.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from birotor_tools.foxglove_client import FoxgloveClient, decoder

ROOT = Path(__file__).resolve().parents[2]

PERIOD_S = 0.01


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['BIROTOR_ROOT'] = str(ROOT)
    return env


def _url_from(directory: Path, pattern: str, process: subprocess.Popen,
              timeout_s: float = 60.0) -> str:
    """The bridge's URL from the first log under ``directory`` matching ``pattern``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for log in directory.glob(pattern):
            found = re.search(r'ws://127\.0\.0\.1:(\d+)', log.read_text(errors='replace'))
            if found:
                return found.group(0)
        if process.poll() is not None:
            raise RuntimeError('the process ended before the bridge started: '
                               f'{process.communicate()[0]}')
        time.sleep(0.1)
    raise RuntimeError('the bridge did not log its URL')


def latency(count: int, batch_period_s: float) -> list[float]:
    """Latencies [ms] of ``count`` Odometry messages from a ROS publisher to the client."""
    from nav_msgs.msg import Odometry
    import rclpy

    from birotor_msgs_py import topics
    rclpy.init()
    node = rclpy.create_node('bench_foxglove_publisher')
    publisher = node.create_publisher(Odometry, '/bench_foxglove/odometry', topics.QOS_STREAM)
    log = Path(tempfile.mkdtemp()) / 'bridge.log'
    with open(log, 'w') as out:
        bridge = subprocess.Popen(
            [sys.executable, '-m', 'birotor_tools.foxglove_bridge', '--ros-args', '-p',
             'port:=0', '-p', 'discovery_period_s:=0.2', '-p',
             f'batch_period_s:={batch_period_s!r}'], stdout=out, stderr=subprocess.STDOUT,
            env=_env())
    stop = threading.Event()

    def publish() -> None:
        message = Odometry()
        message.header.frame_id = 'odom'
        while not stop.is_set():
            now = time.time_ns()
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(now, 10 ** 9)
            publisher.publish(message)
            stop.wait(PERIOD_S)

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        client = FoxgloveClient(_url_from(log.parent, log.name, bridge))
        client.wait_for(lambda: client.topic('/bench_foxglove/odometry'), 30.0, 'the channel')
        client.subscribe('/bench_foxglove/odometry')
        decode = decoder(client.topic('/bench_foxglove/odometry'))
        samples: list[float] = []
        while len(samples) < count:
            frame = client.ws.recv(timeout=10.0)
            arrival = time.time_ns()
            if isinstance(frame, bytes) and frame[0] == 1:
                stamp = decode(bytes(frame[13:])).header.stamp
                samples.append((arrival - stamp.sec * 10 ** 9 - stamp.nanosec) * 1e-6)
        client.close()
    finally:
        stop.set()
        thread.join()
        bridge.send_signal(signal.SIGINT)
        bridge.wait(timeout=20.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return samples[10:]  # the first ones include the subscription's set-up


def cpu_per_step(scenario: Path, with_client: bool) -> tuple[float, float, float]:
    """(bridge CPU ms per step, stepping real-time factor, steps) of one lock-step run."""
    bags = Path(tempfile.mkdtemp())
    process = subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', str(bags),
         '--no-report', '--foxglove', '0'], env=_env(), cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    received = [0]
    if with_client:
        client = FoxgloveClient(_url_from(bags, '*/logs/foxglove_bridge.log', process))
        client.wait_for(lambda: client.topic('/odometry') and client.topic('/controller/state'),
                        30.0, 'the graph')
        for channel in list(client.channels.values()):
            client.subscribe(channel['topic'])
        try:
            while process.poll() is None:
                client.poll(0.2)
        except Exception:  # the server closes the connection when the run ends
            pass
        received[0] = sum(len(m) for m in client.messages.values())
    out, _ = process.communicate(timeout=300.0)
    cpu = re.search(r'foxglove_bridge (\d+\.\d+) s', out)
    sim = re.search(r'sim_time_s\s+(\d+\.\d+)', out)
    rtf = re.search(r'stepping_real_time_factor (\d+\.\d+)', out)
    if not (cpu and sim and rtf):
        raise RuntimeError(f'unexpected launcher output:\n{out}')
    steps = float(sim.group(1)) / PERIOD_S
    if with_client:
        print(f'    (client received {received[0]} messages)')
    return float(cpu.group(1)) * 1e3 / steps, float(rtf.group(1)), steps


def main() -> int:
    """Print the bridge's latency and CPU per step; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--scenario', default=str(ROOT / 'ros_ws/scenarios/paper_case_a.yaml'))
    parser.add_argument('--messages', type=int, default=1000)
    args = parser.parse_args()
    for batch_period_s in (0.02, 0.0):
        samples = sorted(latency(args.messages, batch_period_s))
        p99 = samples[min(len(samples) - 1, int(0.99 * len(samples)))]
        print(f'latency publisher -> Foxglove client, Odometry at 100 Hz, batch_period_s '
              f'{batch_period_s:g}, {len(samples)} messages: median '
              f'{statistics.median(samples):.2f} ms, p99 {p99:.2f} ms, max {samples[-1]:.2f} ms')
    for with_client in (True, False):
        ms, rtf, steps = cpu_per_step(Path(args.scenario), with_client)
        print(f'bridge CPU per control step, {Path(args.scenario).stem} lock-step, '
              f"{'a client on every topic' if with_client else 'no client'}: {ms:.3f} ms "
              f'({steps:.0f} steps, stepping {rtf:.2f}x real time)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
