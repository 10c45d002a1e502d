"""
Compare the paper's law and the momentum-aware LQR on both gyroscopic settings.

Usage (from the repository root, after ``source ros_ws/env.sh``):
  python ros_ws/tools/compare_laws.py [--seed N] [--directions 1|2|4] [--no-sweep]

Table 1: laws x settings x the paper's cases A, B, C (paper_cases.paper_case: already in
emergency mode, no ground, motor 2 failed). The LQR is designed for the setting it flies on;
two extra rows fly it with the design for the other sign. Columns: RMS / max position error
during the trajectory [cm], landing error (distance to the landing point at the end) [cm],
max tilt of the thrust axis from vertical [deg], fraction of steps with a clamped rotor,
mean compute time per step [us], outcome.

Table 2 (robustness): from a four-rotor hover at 3 m with an initial tilt (roll = pitch =
tilt / sqrt 2) and body rates (p, q) of the given magnitude, motor 2 fails at t = 0; the
nominal law flies one period, then the emergency law lands on the planner's plan to the
origin (ground on). A cell is the touchdown distance from the origin [cm] (worst over the rate
directions: (1, 1), (1, -1), (-1, -1), (-1, 1) / sqrt 2 in FLU, the first --directions of
them); '*' = no ground contact within 30 s (the vehicle settled on the plan's end point at
z = 0 without crossing it: the 3-D distance at the end), DIV = the law gave up or the error
passed 5 m, '!' = touchdown tilt > 10 deg. A cell fails when DIV, '!' or >= 10 cm. Last
column: the smallest tilt that fails at that rate.

Every run is flown by the in-process engine (birotor_tools.paper_cases: the flight
software's own cores, the law chosen as the controller node chooses it from the scenario).
"""

import argparse
import math
import sys

import numpy as np

from birotor_control.params import EmergencyLaw
from birotor_node_kit.shared_parameters import GyroscopicModel
from birotor_tools.paper_cases import fly, hover_failure, paper_case

CASES = ('A', 'B', 'C')
SETTINGS = tuple(model.value for model in GyroscopicModel)  # paper, consistent
SWEEP_RATES_RAD_S = (0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0)
SWEEP_TILTS_DEG = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0)
RATE_DIRECTIONS = ((1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0))
SWEEP_START_M = (0.0, 0.0, 3.0)
SWEEP_OK_ERROR_M = 0.10
SWEEP_OK_TILT_RAD = math.radians(10.0)


def _max_tilt_deg(result) -> float:
    rpy = result.rpy_rad[result.birotor_active]
    if not rpy.size:
        return math.nan
    cos_tilt = np.clip(np.cos(rpy[:, 0]) * np.cos(rpy[:, 1]), -1.0, 1.0)
    return float(np.degrees(np.max(np.arccos(cos_tilt))))


def _cm(x: float) -> str:
    return '    -  ' if math.isnan(x) else f'{100.0 * x:7.2f}'


def print_cases(seed: int) -> None:
    """Table 1."""
    rows = [(EmergencyLaw.PAPER, s, None) for s in SETTINGS]
    rows += [(EmergencyLaw.MOMENTUM, s, s) for s in SETTINGS]
    rows += [(EmergencyLaw.MOMENTUM, s, d) for s, d in (('paper', 'consistent'),
                                                 ('consistent', 'paper'))]
    header = ('law           setting     design      case | traj RMS   max  | landing | '
              'max tilt | sat  | us  | outcome')
    print(header)
    print('-' * len(header))
    for law, setting, design in rows:
        for case in CASES:
            result = fly(paper_case(case, setting, seed=seed, law=law,
                                    lqr_design=design))
            m = result.metrics()
            outcome = (f'DIVERGED at {m.divergence_time_s:.2f} s' if m.diverged else 'ok')
            print(f'{law:12s}  {setting:10s}  {design or "-":10s}  {case:4s} | '
                  f'{_cm(m.rms_error_trajectory_m)} {_cm(m.max_error_trajectory_m)} | '
                  f'{_cm(m.final_error_m)} | {_max_tilt_deg(result):7.2f}  | '
                  f'{m.saturation_fraction:4.2f} | {1e6 * m.compute_mean_s:3.0f} | {outcome}')
    print()


def sweep_cell(setting: str, rate: float, tilt_deg: float, direction: tuple[float, float],
               law: str = EmergencyLaw.PAPER) -> tuple[float, str, bool]:
    """One failure from hover: (badness: error [m] or inf, cell text, ok)."""
    t = math.radians(tilt_deg) / math.sqrt(2.0)
    d = np.asarray(direction) / math.sqrt(2.0)
    result = fly(hover_failure(2, SWEEP_START_M, fault_onset_s=0.0, duration_s=30.0,
                               gyroscopic_model=setting, law=law,
                               roll_rad=t, pitch_rad=t,
                               angular_velocity_rad_s=(rate * d[0], rate * d[1], 0.0)))
    m = result.metrics()
    if m.diverged:
        return math.inf, '  DIV ', False
    # no contact: the plan ends at rest on the ground and a law that tracks it exactly
    # approaches z = 0 without crossing it; final_error_m is then the 3-D distance at the end
    hard = result.touchdown is not None and result.touchdown['tilt'] > SWEEP_OK_TILT_RAD
    ok = m.final_error_m < SWEEP_OK_ERROR_M and not hard
    mark = '!' if hard else ('*' if result.touchdown is None else ' ')
    badness = m.final_error_m + (1e3 if not ok else 0.0)
    return badness, f'{100.0 * m.final_error_m:5.1f}{mark}', ok


def print_sweep(directions: int) -> None:
    """Table 2."""
    for law, setting in ((EmergencyLaw.PAPER, 'paper'), (EmergencyLaw.PAPER, 'consistent'),
                         (EmergencyLaw.MOMENTUM, 'paper'), (EmergencyLaw.MOMENTUM, 'consistent')):
        print(f'{law} on {setting} (touchdown error [cm], worst of {directions} rate '
              'directions)')
        print('  |w| [rad/s] \\ tilt [deg]: '
              + ' '.join(f'{t:6.0f}' for t in SWEEP_TILTS_DEG) + '   first failing tilt')
        for rate in SWEEP_RATES_RAD_S:
            cells, first_fail = [], None
            for tilt in SWEEP_TILTS_DEG:
                runs = [sweep_cell(setting, rate, tilt, direction, law)
                        for direction in RATE_DIRECTIONS[:directions if rate > 0.0 else 1]]
                _, text, ok = max(runs, key=lambda run_: run_[0])
                cells.append(text)
                if not ok and first_fail is None:
                    first_fail = tilt
            fail = '-' if first_fail is None else f'{first_fail:.0f} deg'
            print(f'  {rate:11.0f}              ' + ' '.join(cells) + f'   {fail}')
        print()


def main(argv: list[str] | None = None) -> int:
    """Print both tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seed', type=int, default=1, help='noise seed of case B')
    parser.add_argument('--directions', type=int, default=2, choices=(1, 2, 4),
                        help='rate directions per sweep cell (worst reported)')
    parser.add_argument('--no-sweep', action='store_true', help='only the case table')
    parser.add_argument('--no-cases', action='store_true', help='only the sweep')
    args = parser.parse_args(argv)
    if not args.no_cases:
        print_cases(args.seed)
    if not args.no_sweep:
        print_sweep(args.directions)
    return 0


if __name__ == '__main__':
    sys.exit(main())
