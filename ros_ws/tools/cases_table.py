"""
Print the table of the paper's case studies A, B, C on both gyroscopic settings.

Usage (from the repository root, after ``source ros_ws/env.sh``):
  python ros_ws/tools/cases_table.py [--seed N] [--latency STEPS]

Each case is flown by the in-process engine (birotor_tools.paper_cases: the flight
software's own cores, no ROS).

Columns: RMS / max position error during the trajectory and during the final hold [cm],
final error [cm] (distance to the landing point at the end), max |uncontrolled angle| [deg]
(roll for a motor-2 failure), fraction of control steps with a clamped rotor, controller
compute time per step (frame conversion + law; mean and 99th percentile) [us], and where a
run diverged, when and how.
"""

import argparse
import math
import sys

from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_tools.paper_cases import fly, paper_case

CASES = ('A', 'B', 'C')
SETTINGS = tuple(model.value for model in GyroscopicModel)  # paper, consistent


def _cm(x: float) -> str:
    return '   -  ' if math.isnan(x) else f'{100.0 * x:6.2f}'


def main(argv: list[str] | None = None) -> int:
    """Run the six cases and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seed', type=int, default=1, help='noise seed of case B')
    parser.add_argument('--latency', type=int, default=0, help='command delay [periods]')
    args = parser.parse_args(argv)
    header = ('case  gyro        | traj RMS  max | hold RMS  max | final | max|unc| | sat  | '
              'compute mean p99 | outcome')
    print(header)
    print('                  |   [cm]        |   [cm]        | [cm]  |  [deg]   | frac | '
          '    [us]         |')
    print('-' * len(header))
    for case in CASES:
        for setting in SETTINGS:
            result = fly(paper_case(case, setting, seed=args.seed,
                                    latency_steps=args.latency))
            m = result.metrics()
            if m.diverged:
                outcome = f'DIVERGED at {m.divergence_time_s:.2f} s: {m.divergence_reason}'
            else:
                outcome = 'ok'
            print(f'{case:4s}  {setting:10s}  | {_cm(m.rms_error_trajectory_m)} '
                  f'{_cm(m.max_error_trajectory_m)} | {_cm(m.rms_error_hold_m)} '
                  f'{_cm(m.max_error_hold_m)} | {_cm(m.final_error_m)} | '
                  f'{math.degrees(m.max_uncontrolled_angle_rad):7.2f}  | '
                  f'{m.saturation_fraction:4.2f} | {1e6 * m.compute_mean_s:6.0f} '
                  f'{1e6 * m.compute_p99_s:6.0f}    | {outcome}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
