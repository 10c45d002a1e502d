"""Campaign throughput: main-demo runs per second by executor and worker count. Prints numbers.

    python ros_ws/tools/bench_campaign.py [--runs N] [--full N] [--rows pool1,pool2,dask1,dask2]

Each row runs N samples of the main demo (ros_ws/scenarios/demo_inflight_failure.yaml, the
failure time drawn in [6.5, 7.5] s so that no two runs are the same) through
birotor_tools.campaign.run_campaign into a fresh directory, with the in-process engine: the
local process pool (the default executor) with 1 and 2 workers, and a Dask LocalCluster on
127.0.0.1 with 1 and 2 workers. It prints, per row, the executor's start-up (the pool or
cluster started and every worker's engine imported), the wall time of the samples after it and
the runs per second they give (the steady rate), the same including the start-up (what a user
waits for), the CPU time per run: in its worker process (the flight and whatever else that
process does meanwhile, e.g. Dask's event loop) with the flight's real-time factor on that
CPU, in this process while the samples ran (the campaign loop, the Parquet batches, and for a
LocalCluster its scheduler and nannies), and of every process from start-up to shutdown; and
the load average before and after the row. CPU times are less inflated by the machine's load
than wall times, not immune to it. Then the 2-worker speed-up of each
executor and the Dask overhead (1 - Dask rate / pool rate at equal workers). ``--full N``
adds one run of N samples with the default executor (the target: 1,000 in at most 2 min).

Timings on a shared machine are noisy: the load average is printed with them.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import resource
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[2]

CAMPAIGN = """\
name: bench_main_demo
base: demo_inflight_failure
seed: 1
samples: {samples}
vary:
  fault.onset_time_s: {{uniform: [6.5, 7.5]}}
"""


def _import_engine() -> int:
    from birotor_tools import engine  # noqa: F401
    return os.getpid()


def _warm(handle, workers: int) -> None:
    """Start every worker and import the engine in it (Dask: on each worker)."""
    from concurrent.futures import wait

    from birotor_tools.campaign import ensure_executor
    if hasattr(handle.executor, 'run'):  # a distributed.Client
        handle.executor.run(_import_engine)
        return
    executor, _owned = ensure_executor(handle.executor)
    wait([executor.submit(_import_engine) for _ in range(workers)])


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def measure(samples: int, workers: int, dask: str | None, folder: Path) -> dict:
    """One row: run `samples` main demos; times and rates."""
    from birotor_tools.campaign import load_campaign, make_executor, run_campaign

    path = folder / f'bench-{dask or "pool"}-{workers}-{samples}.yaml'
    path.write_text(CAMPAIGN.format(samples=samples))
    campaign = load_campaign(path, ROOT)
    load = os.getloadavg()[0]
    # workers are children of this process: their CPU counts once shut down (waited for)
    cpu_start = _cpu(resource.RUSAGE_SELF) + _cpu(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    handle = make_executor(workers, dask)
    try:
        _warm(handle, workers)
        started, parent_start = time.perf_counter(), _cpu(resource.RUSAGE_SELF)
        summary = run_campaign(campaign, folder / path.stem, handle.executor,
                               progress=False, report=False,
                               executor_description=handle.description)
        parent_cpu = _cpu(resource.RUSAGE_SELF) - parent_start
    finally:
        handle.close()
    end = time.perf_counter()
    all_cpu = _cpu(resource.RUSAGE_SELF) + _cpu(resource.RUSAGE_CHILDREN) - cpu_start
    wall, steady = end - start, end - started
    return {'executor': handle.description, 'runs': summary['runs'], 'wall_s': wall,
            'startup_s': started - start, 'steady_s': steady,
            'runs_per_s': summary['runs'] / steady, 'with_startup': summary['runs'] / wall,
            'errors': summary['errors'],
            'recovered': summary['recovered'], 'sim_time_s': summary['sim_time_s'],
            'sample_wall_s': summary['sample_wall_time_s'],
            'sample_cpu_s': summary['sample_cpu_time_s'],
            'parent_cpu_s': parent_cpu, 'all_cpu_s': all_cpu,
            'load': (load, os.getloadavg()[0])}


def _print(row: dict) -> None:
    cpu = row['sample_cpu_s'] / row['runs']
    rtf = row['sim_time_s'] / row['sample_cpu_s'] if row['sample_cpu_s'] else float('nan')
    print(f"  {row['executor']:<30} start-up {row['startup_s']:5.1f} s, {row['runs']} runs in "
          f"{row['steady_s']:6.1f} s = {row['runs_per_s']:5.2f} runs/s "
          f"({row['with_startup']:5.2f} with the start-up) | CPU per run: worker {cpu:.3f} s "
          f"({rtf:.0f}x real time), here {1000 * row['parent_cpu_s'] / row['runs']:.1f} ms, "
          f"all processes with the start-up {row['all_cpu_s'] / row['runs']:.3f} s | "
          f"load {row['load'][0]:.1f} -> {row['load'][1]:.1f} | errors {row['errors']}",
          flush=True)


def main(argv: list[str] | None = None) -> int:
    """Print the campaign throughput rows; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=100, help='samples per row')
    parser.add_argument('--full', type=int, default=0,
                        help='also N samples with the default executor (2 workers)')
    parser.add_argument('--rows', default='pool1,pool2,dask1,dask2')
    args = parser.parse_args(argv)
    from birotor_tools import engine  # noqa: F401  (warm before the pool forks)

    print(f'campaign throughput, main demo, {args.runs} runs per row, {os.cpu_count()} CPUs, '
          f'load average {os.getloadavg()[0]:.2f} (shared machines: noisy)', flush=True)
    rows = {}
    with tempfile.TemporaryDirectory(prefix='bench_campaign_') as tmp:
        folder = Path(tmp)
        # one warm-up run (numba's cache, imports) that is not counted
        measure(2, 1, None, folder)
        for name in args.rows.split(','):
            kind, workers = name[:-1], int(name[-1])
            rows[name] = measure(args.runs, workers, 'local' if kind == 'dask' else None,
                                 folder)
            _print(rows[name])
        for kind in ('pool', 'dask'):
            if f'{kind}1' in rows and f'{kind}2' in rows:
                print(f"  {kind}: 2 workers / 1 worker = "
                      f"{rows[f'{kind}2']['runs_per_s'] / rows[f'{kind}1']['runs_per_s']:.2f}x")
        for n in (1, 2):
            if f'pool{n}' in rows and f'dask{n}' in rows:
                overhead = 1.0 - rows[f'dask{n}']['runs_per_s'] / rows[f'pool{n}']['runs_per_s']
                print(f'  Dask overhead at {n} worker(s): {100 * overhead:+.1f} % of the pool '
                      'rate')
        if args.full:
            row = measure(args.full, 2, None, folder)
            _print(row)
            print(f"  {args.full} runs with the default executor in {row['wall_s']:.1f} s "
                  f"with the start-up (target <= 120 s), load average "
                  f"{os.getloadavg()[0]:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
