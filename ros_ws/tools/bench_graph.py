"""Benchmark of the whole graph in lock-step: prints numbers, asserts nothing.

    python ros_ws/tools/bench_graph.py [scenario ...]   (default: the main demo and case A)

For each scenario it runs the launcher (recorder on, report off) and prints the wall time,
the real-time factor of the whole run (start-up of the processes included), the
controller's compute time per step (from the recorded ControllerState.compute_time), the
messages per second through the recorder, and the tracking numbers.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ('demo_inflight_failure', 'paper_case_a')


def compute_times(run_dir: Path) -> np.ndarray:
    from birotor_tools.bag_reader import open_bag
    bag = open_bag(str(run_dir))
    return np.array([m.compute_time for _, _, _, m in bag.iter_messages(['/controller/state'])])


def main(argv: list[str]) -> int:
    names = argv or list(DEFAULT)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', BIROTOR_ROOT=str(ROOT))
    rows = []
    with tempfile.TemporaryDirectory() as bags:
        for name in names:
            scenario = ROOT / 'ros_ws' / 'scenarios' / f'{name}.yaml'
            print(f'bench: running {name} ...', flush=True)
            result = subprocess.run([sys.executable, '-m', 'birotor_tools.launcher',
                                     str(scenario), '--bags', bags, '--no-report'],
                                    env=env, capture_output=True, text=True)
            run_dirs = sorted(Path(bags).glob(f'{name}-*'))
            if result.returncode != 0 or not run_dirs:
                print(result.stdout[-2000:], result.stderr[-2000:])
                rows.append((name, None, None))
                continue
            run_dir = run_dirs[-1]
            summary = json.loads((run_dir / 'summary.json').read_text())
            rows.append((name, summary, compute_times(run_dir)))
    print()
    print('| scenario | sim s | wall s | RTF (all) | RTF (stepping) | controller us mean / p99 | '
          'recorder msg/s | RMS / max tracking cm | landing error cm |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, summary, times in rows:
        if summary is None:
            print(f'| {name} | failed | | | | | | | |')
            continue
        wall = summary['wall_time_s']
        rate = summary['messages_recorded'] / wall if summary['messages_recorded'] else 0
        print(f"| {name} | {summary['sim_time_s']:.1f} | {wall:.1f} | "
              f"{summary['real_time_factor']:.2f} | {summary['stepping_real_time_factor']:.2f} | "
              f"{times.mean() * 1e6:.0f} / "
              f'{np.percentile(times, 99) * 1e6:.0f} | {rate:.0f} | '
              f"{summary['rms_tracking_error_m'] * 100:.2f} / "
              f"{summary['max_tracking_error_m'] * 100:.2f} | "
              f"{summary['landing_error_m'] * 100:.2f} |")
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
