"""Benchmark of the whole graph in lock-step: prints numbers, asserts nothing.

    python ros_ws/tools/bench_graph.py [--repeat N] [--layout separate|composed|both]
        [--cpu-placement auto|none|both] [--cpu-latency none|hold|both] [scenario ...]
        (default: the main demo and case A, once each, both layouts, both placements, no CPU
        latency request: ``hold`` or ``both`` ask for one, a machine-wide power setting)

For each scenario it runs the launcher (recorder on, report off) and prints the wall time,
the real-time factor of the whole run (start-up of the processes included) and while the
simulator steps, the controller's compute time per step (from the recorded
ControllerState.compute_time), the messages per second through the recorder, and the
tracking numbers, for each process layout: every node its own process (the default, what
`make demo` runs) and the flight software composed in one process (`--compose`). A second
table says where the CPU goes: each process's CPU time per
control step (its main thread and its other threads, the middleware's), sampled from /proc
over the middle 60 % of the stepping (Linux only; omitted elsewhere).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ('demo_inflight_failure', 'paper_case_a')
PROCESSES = ('simulator', 'controller', 'mode_manager', 'planner', 'flight_software', 'record',
             'launcher')
CLOCK_TICKS = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100


def compute_times(run_dir: Path) -> np.ndarray:
    """The controller's compute time per step, from the run's /controller/state."""
    from birotor_tools.bag_reader import open_bag
    bag = open_bag(str(run_dir))
    return np.array([m.compute_time for _, _, _, m in bag.iter_messages(['/controller/state'])])


def process_label(cmdline: list[str]) -> str | None:
    """Which graph process a command line is (by its executable or -m module)."""
    if len(cmdline) < 2:
        return None
    program = cmdline[2] if cmdline[1] == '-m' and len(cmdline) > 2 else cmdline[1]
    program = program.rsplit('/', 1)[-1]
    if program == 'container':
        return 'flight_software'
    return next((name for name in PROCESSES if name in program), None)


def sample_cpu(root_pid: int, labels: dict[int, str | None]
               ) -> dict[str, tuple[float, float]]:
    """CPU seconds (main thread, other threads) of the launcher and its children, by label.

    ``labels`` caches each pid's label (None: not ours) across samples, so that a sample
    reads the command line of a process once: the sampler runs beside the graph it measures.
    """
    sample: dict[str, tuple[float, float]] = {}
    for proc in Path('/proc').glob('[0-9]*'):
        pid = int(proc.name)
        try:
            if pid not in labels:
                cmdline = (proc / 'cmdline').read_bytes().decode(errors='replace').split('\0')
                if not cmdline[0]:
                    continue  # no command line yet (a process being exec'd): look again
                label = process_label(cmdline)
                if label is not None and pid != root_pid:
                    ppid = int((proc / 'stat').read_text().rsplit(')', 1)[1].split()[1])
                    label = label if ppid == root_pid else None
                if label == 'launcher' and pid != root_pid:
                    continue  # a child between fork and exec: look again next time
                labels[pid] = label
            label = labels[pid]
            if label is None:
                continue
            main = other = 0.0
            for task in (proc / 'task').iterdir():
                fields = (task / 'stat').read_text().rsplit(')', 1)[1].split()
                seconds = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
                if task.name == proc.name:
                    main += seconds
                else:
                    other += seconds
            sample[label] = (main, other)
        except (OSError, IndexError, ValueError):
            continue  # the process ended while we read it
    return sample


def run_one(name: str, bags: str, env: dict, layout: str, placement: str = 'auto',
            latency: str = 'none') -> tuple[dict | None, np.ndarray | None, dict]:
    """Fly one scenario through the launcher, sampling its processes' CPU; (summary, compute times,
    CPU per step), Nones when the run failed."""
    scenario = ROOT / 'ros_ws' / 'scenarios' / f'{name}.yaml'
    before = set(Path(bags).glob(f'{name}-*'))
    compose = ['--compose'] if layout == 'composed' else []
    launcher = subprocess.Popen(
        [sys.executable, '-m', 'birotor_tools.launcher', str(scenario), '--bags', bags,
         '--no-report', '--cpu-placement', placement, '--cpu-latency', latency, *compose],
        env=env,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    samples: list[tuple[float, dict]] = []
    labels: dict[int, str | None] = {}
    linux = Path('/proc/self/task').is_dir()
    while launcher.poll() is None:
        if linux:
            samples.append((time.time(), sample_cpu(launcher.pid, labels)))
        time.sleep(0.05)
    output = launcher.stdout.read()
    run_dirs = sorted(set(Path(bags).glob(f'{name}-*')) - before)
    if launcher.returncode != 0 or not run_dirs:
        print(output[-3000:])
        return None, None, {}
    run_dir = run_dirs[-1]
    summary = json.loads((run_dir / 'summary.json').read_text())
    import yaml
    physics = (yaml.safe_load(scenario.read_text()) or {}).get('physics') or {}
    period_s = float(physics.get('control_period_s', 0.01))
    summary['control_period_s'] = period_s  # for the per-CPU table (not in summary.json)
    return summary, compute_times(run_dir), cpu_per_step(run_dir, summary, samples, period_s)


def cpu_per_step(run_dir: Path, summary: dict, samples: list, period_s: float) -> dict:
    """Per process, CPU microseconds per control step (main, other threads) while stepping."""
    log = ''.join(path.read_text(errors='replace')
                  for path in (run_dir / 'logs').glob('*simulator*'))
    started = re.search(r'\[(\d+\.\d+)\] \[simulator\]: simulation started', log)
    rate = summary.get('stepping_real_time_factor') or 0.0
    if not samples or started is None or rate <= 0.0:
        return {}
    stepping_s = summary['sim_time_s'] / rate
    begin = float(started.group(1)) + 0.2 * stepping_s
    end = float(started.group(1)) + 0.8 * stepping_s
    first = min(samples, key=lambda item: abs(item[0] - begin))
    last = min(samples, key=lambda item: abs(item[0] - end))
    window_s = last[0] - first[0]
    steps = window_s * rate / period_s
    if steps <= 0:
        return {}
    return {label: ((last[1][label][0] - first[1][label][0]) / steps * 1e6,
                    (last[1][label][1] - first[1][label][1]) / steps * 1e6)
            for label in PROCESSES if label in first[1] and label in last[1]}


def main(argv: list[str]) -> int:
    """Print the lock-step graph's rates; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenarios', nargs='*', default=list(DEFAULT))
    parser.add_argument('--repeat', type=int, default=1, help='runs per scenario')
    parser.add_argument('--layout', choices=('separate', 'composed', 'both'), default='both',
                        help='process layout (separate: every node its own process)')
    parser.add_argument('--cpu-placement', choices=('auto', 'none', 'both'), default='both',
                        help="the launcher's --cpu-placement (auto pins on a 2-CPU machine)")
    parser.add_argument('--cpu-latency', choices=('none', 'hold', 'both'), default='none',
                        help="the launcher's --cpu-latency (hold: a 0 us wake-up latency "
                             'request where /dev/cpu_dma_latency is writable, opt-in: it is a '
                             'machine-wide power setting; both: each row with and without)')
    args = parser.parse_args(argv)
    latencies = ('hold', 'none') if args.cpu_latency == 'both' else (args.cpu_latency,)
    layouts = ('separate', 'composed') if args.layout == 'both' else (args.layout,)
    placements = ('auto', 'none') if args.cpu_placement == 'both' else (args.cpu_placement,)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', BIROTOR_ROOT=str(ROOT))
    rows = []
    with tempfile.TemporaryDirectory() as bags:
        for name in args.scenarios:
            for layout in layouts:
                for attempt in range(args.repeat):
                    for placement in placements:
                        for latency in latencies:
                            print(f'bench: running {name} ({layout}, cpu {placement}, latency '
                                  f'{latency}) ({attempt + 1}/{args.repeat}) ...', flush=True)
                            summary, *rest = run_one(name, bags, env, layout, placement,
                                                     latency)
                            held = bool(summary and summary['cpu_latency']['held'])
                            label = (f'{name} ({layout}, cpu {placement}, latency '
                                     f"{'0 us' if held else 'default'})")
                            rows.append((label, summary, *rest))
    print()
    print('| scenario | sim s | wall s | start-up / shutdown s | RTF (all) | RTF (stepping) | '
          'controller us mean / p99 | recorder msg/s | RMS / max tracking cm | '
          'landing error cm |')
    print('| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |')
    for name, summary, times, _ in rows:
        if summary is None:
            print(f'| {name} | failed | | | | | | | | |')
            continue
        wall = summary['wall_time_s']
        phases = summary.get('wall_phases_s') or {}
        rate = summary['messages_recorded'] / wall if summary['messages_recorded'] else 0
        print(f"| {name} | {summary['sim_time_s']:.1f} | {wall:.1f} | "
              f"{phases.get('startup') or 0:.1f} / {phases.get('shutdown') or 0:.1f} | "
              f"{summary['real_time_factor']:.2f} | {summary['stepping_real_time_factor']:.2f} | "
              f"{times.mean() * 1e6:.0f} / "
              f'{np.percentile(times, 99) * 1e6:.0f} | {rate:.0f} | '
              f"{summary['rms_tracking_error_m'] * 100:.2f} / "
              f"{summary['max_tracking_error_m'] * 100:.2f} | "
              f"{summary['landing_error_m'] * 100:.2f} |")
    cpu_rows = [(name, summary, cpu) for name, summary, _, cpu in rows if cpu]
    if cpu_rows:
        print()
        print('CPU per control step while stepping, us (main thread + other threads); pinned, '
              'also the sum on each CPU against the wall time of a step:')
        print('| scenario | ' + ' | '.join(PROCESSES) + ' | total | per CPU / step |')
        print('| --- |' + ' ---: |' * (len(PROCESSES) + 2))
        for name, summary, cpu in cpu_rows:
            cells = [f'{cpu[p][0]:.0f} + {cpu[p][1]:.0f}' if p in cpu else '-'
                     for p in PROCESSES]
            total = sum(main + other for main, other in cpu.values())
            print(f'| {name} | ' + ' | '.join(cells) + f' | {total:.0f} | '
                  f'{per_cpu_text(summary, cpu)} |')
    return 0


def per_cpu_text(summary: dict, cpu: dict) -> str:
    """'CPU 0 1210, CPU 1 1130 / 1270': the CPU per step of the processes pinned to each
    CPU (summary.json's cpu_placement) and a step's wall time, in us; '-' if not pinned."""
    placement = summary.get('cpu_placement') or {}
    applied = placement.get('applied') or {}
    rate = summary.get('stepping_real_time_factor') or 0.0
    if not placement.get('planned'):
        return '-'
    names = {'record': 'recorder'}
    load: dict[int, float] = {}
    for label, (main, other) in cpu.items():
        cpus = applied.get(names.get(label, label))
        if not cpus or len(cpus) != 1:
            return '-'
        load[cpus[0]] = load.get(cpus[0], 0.0) + main + other
    if not load or rate <= 0.0:
        return '-'
    step_us = summary['control_period_s'] * 1e6 / rate  # a step's wall time
    return ', '.join(f'CPU {c} {us:.0f}' for c, us in sorted(load.items())) + \
        f' / {step_us:.0f}'


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
