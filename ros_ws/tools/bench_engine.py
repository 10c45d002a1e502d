"""Real-time factor of the in-process engine (birotor_tools.engine) on one core.

    python ros_ws/tools/bench_engine.py [SCENARIO ...] [--repeat N] [--profile [N]]

For each scenario (default: the main demo, ros_ws/scenarios/demo_inflight_failure.yaml) it
flies the scenario N times in this process and prints the sim time, the set-up and summary
time (cores built from the parameters, where the momentum law solves its Riccati equations,
and the summary computed), and the flight's wall and CPU time with their real-time factors
(best and median of the repeats; the CPU time is this process's, less disturbed by other
load on the machine than the wall time). --profile adds a cProfile of one flight: the
functions with the most own time, and the share of the flight software's parts (laws, frame
conversions, simulator, mode manager, planner, engine).
"""

from __future__ import annotations

import argparse
import cProfile
from pathlib import Path
import pstats
import statistics
import sys
import time

from birotor_tools import engine
from birotor_tools.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / 'ros_ws' / 'scenarios' / 'demo_inflight_failure.yaml'

# Where a function's own time is counted in the profile's breakdown (by its file).
PARTS = (
    ('laws (momentum, paper, nominal, allocation)', ('momentum_law.py', 'birotor_law.py',
                                                      'nominal_law.py', 'allocation.py',
                                                      'filters.py')),
    ('frame conversions (frames.py)', ('frames.py',)),
    ('supervisor and controller step', ('supervisor.py', 'controller_core.py')),
    ('simulator (physics, measurement)', ('simulator.py', 'dynamics.py', 'rotations.py',
                                          'stepping.py')),
    ('mode manager', ('mode_manager.py', 'mode_heartbeat.py')),
    ('planner (sampling, landing plan)', ('planner_core.py', 'schedule.py', 'trajectory.py',
                                          'polynomial.py', 'paths.py', 'landing.py',
                                          'mission.py', 'cases.py')),
    ('odometry and setpoint samples', ('samples.py',)),
    ('engine and metrics', ('engine.py', 'metrics.py')),
)


def fly(path: Path) -> tuple[float, float, float, float]:
    """(set-up wall [s], flight wall [s], flight CPU [s], sim time [s]) of one flight."""
    scenario = load_scenario(path, ROOT)
    started = time.perf_counter()
    run = engine.run_scenario(scenario)
    total_s = time.perf_counter() - started
    return total_s - run.wall_time_s, run.wall_time_s, run.cpu_time_s, run.sim_time_s


def profile(path: Path, top: int) -> None:
    """cProfile one flight (set-up included): own time per function and per part."""
    profiler = cProfile.Profile(time.process_time)
    scenario = load_scenario(path, ROOT)
    profiler.enable()
    engine.run_scenario(scenario)
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = sum(row[2] for row in stats.stats.values())
    shares: dict[str, float] = {}
    for (filename, _line, _name), row in stats.stats.items():
        part = next((label for label, files in PARTS
                     if any(filename.endswith('/' + f) for f in files)), 'numpy, scipy, other')
        shares[part] = shares.get(part, 0.0) + row[2]
    print(f'  profile ({total:.3f} s of CPU under the profiler), own time by part:')
    for part, seconds in sorted(shares.items(), key=lambda item: -item[1]):
        print(f'    {part:46s} {seconds:7.3f} s  {100.0 * seconds / total:5.1f} %')
    print(f'  the {top} functions with the most own time:')
    stats.sort_stats('tottime').print_stats(top)


def main(argv: list[str] | None = None) -> int:
    """Print the in-process engine's rates; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('scenarios', nargs='*', type=Path, default=[DEMO])
    parser.add_argument('--repeat', type=int, default=5, help='flights per scenario')
    parser.add_argument('--profile', type=int, nargs='?', const=25, default=0,
                        help='also profile one flight, listing this many functions')
    args = parser.parse_args(argv)
    print('in-process engine, one core: real-time factor (sim time / flight time)')
    for path in args.scenarios:
        fly(path)  # warm-up: numba's cache, imports
        runs = [fly(path) for _ in range(args.repeat)]
        setup = [r[0] for r in runs]
        walls, cpus, sim_s = [r[1] for r in runs], [r[2] for r in runs], runs[0][3]
        print(f'{path.stem}: {sim_s:.2f} s of sim time, {args.repeat} flights; set-up '
              f'and summary {min(setup) * 1e3:.0f} ms (best)')
        print(f'  wall: best {min(walls):.3f} s ({sim_s / min(walls):6.1f}x), median '
              f'{statistics.median(walls):.3f} s ({sim_s / statistics.median(walls):6.1f}x)')
        print(f'  CPU:  best {min(cpus):.3f} s ({sim_s / min(cpus):6.1f}x), median '
              f'{statistics.median(cpus):.3f} s ({sim_s / statistics.median(cpus):6.1f}x); '
              f'{1e6 * min(cpus) / round(sim_s / 0.01):.0f} us per control period')
        if args.profile:
            profile(path, args.profile)
    return 0


if __name__ == '__main__':
    sys.exit(main())
