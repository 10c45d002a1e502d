"""The end of a run: its directory, summary.json, the report, and the verdict printed.

The launcher (the graph over DDS) and the in-process engine write the same summary in the
same kind of run directory, bags/<scenario>-<YYYYmmdd-HHMMSS>[-<tag>]/, and print the same
lines; both use this module.
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
import sys

from birotor_tools.cpu_placement import Placement
from birotor_tools.scenario import Scenario

#: The summary lines both kinds of run print (the graph adds its wall-time and message lines).
SUMMARY_KEYS = ('landed', 'landing_error_m', 'touchdown_speed_mps', 'max_tilt_deg',
                'rms_tracking_error_m', 'max_tracking_error_m', 'saturation_fraction',
                'sim_time_s')
GRAPH_SUMMARY_KEYS = (*SUMMARY_KEYS, 'wall_time_s', 'wall_phases_s', 'real_time_factor',
                      'stepping_real_time_factor', 'messages_recorded', 'messages_dropped')


def run_dir_name(bags_dir: Path, scenario_name: str, tag: str = '') -> Path:
    """bags_dir/<scenario>-<YYYYmmdd-HHMMSS>[-<tag>], with -1, -2, ... appended while that
    directory exists (two runs in one second). Not created."""
    stem = f'{scenario_name}-{dt.datetime.now().strftime("%Y%m%d-%H%M%S")}'
    if tag:
        stem += f'-{tag}'
    run_dir, suffix = bags_dir / stem, 1
    while run_dir.exists():
        run_dir, suffix = bags_dir / f'{stem}-{suffix}', suffix + 1
    return run_dir


def print_summary(summary: dict, keys: tuple[str, ...]) -> None:
    """Print one line per key of the summary."""
    for key in keys:
        print(f'  {key:22} {summary.get(key)}')


def print_verdict(summary: dict, tolerance_m: float) -> int:
    """Print whether the vehicle landed within tolerance; the exit code (0 yes, 1 no)."""
    landed = summary['landed_within_tolerance']
    verdict = 'LANDED within tolerance' if landed else 'NOT landed within tolerance'
    print(f'launcher: {verdict} ({tolerance_m:g} m)')
    return 0 if landed else 1

def count_log_warnings(logs_dir: Path) -> dict[str, int]:
    """Per log file (node), the number of [WARN], [ERROR] and [FATAL] lines; only nonzero."""
    counts = {}
    for log in sorted(logs_dir.glob('*.log')):
        text = log.read_text(errors='replace')
        count = sum(text.count(f'[{level}]') for level in ('WARN', 'ERROR', 'FATAL'))
        if count:
            counts[log.stem] = count
    return counts


def cpu_placement_record(placement: Placement, applied: dict[str, list[int] | None],
                         recorder_batch_period: float) -> dict:
    """summary.json's cpu_placement: the plan, what each process's threads got, the
    recorder's batch period that goes with the plan, and a warning line for each process
    whose CPUs differ from the plan."""
    record = placement.as_dict()
    record['applied'] = dict(sorted(applied.items()))
    record['recorder_batch_period_s'] = recorder_batch_period
    for name, cpus in record['planned'].items():
        if name in applied and applied[name] is not None and applied[name] != cpus:
            print(f'launcher: warning: {name} ran on CPUs {applied[name]}, planned {cpus}',
                  file=sys.stderr)
    return record


def finish(scenario: Scenario, run_dir: Path, wall_s: float, make_report: bool,
           unclean: list[str], process_layout: str, cpu_placement: dict,
           cpu_latency: dict, phases: dict[str, float | None],
           stepping_rtf: float | None) -> int:
    """summary.json of a graph run (the bag's metrics, the run's wall times, what was
    recorded and dropped, how the processes were placed), the report, the printed verdict;
    the exit code (0 landed within tolerance, 1 not)."""
    from birotor_tools import metrics
    run_data = metrics.load_run(str(run_dir))
    summary = metrics.compute_summary(run_data)
    stats_path = run_dir / 'recording_stats.json'
    recorded = dropped = None
    if stats_path.exists():
        stats = json.loads(stats_path.read_text())
        recorded = stats.get('message_count')
        # Lost on the way: publisher sequence gaps on the graph's topics (not /rosout, whose
        # first lines are logged before the recorder subscribes) plus messages received but
        # not written.
        dropped = sum(topic.get('sequence_gaps', 0) + topic['received'] - topic['written']
                      for name, topic in stats.get('topics', {}).items() if name != '/rosout')
    sim_time = summary.get('sim_time_s') or 0.0
    summary.update({
        'scenario': scenario.name,
        'wall_time_s': round(wall_s, 3),
        'wall_phases_s': phases,
        'real_time_factor': round(sim_time / wall_s, 3) if wall_s > 0 else None,
        'stepping_real_time_factor': (round(stepping_rtf, 3) if stepping_rtf is not None
                                      else None),
        'messages_recorded': recorded,
        'messages_dropped': dropped,
        'landing_tolerance_m': scenario.landing_tolerance_m,
        'unclean_shutdown': unclean,
        'process_layout': process_layout,
        'cpu_placement': cpu_placement,
        'cpu_latency': cpu_latency,
        'log_warnings': count_log_warnings(run_dir / 'logs'),
    })
    landed = metrics.landed_within_tolerance(summary, scenario.landing_tolerance_m,
                                             scenario.max_touchdown_speed_mps)
    summary['landed_within_tolerance'] = landed
    (run_dir / 'summary.json').write_text(json.dumps(summary, indent=2, sort_keys=True) + '\n')
    if make_report:
        from birotor_tools import report
        report.main([str(run_dir), '--out', str(run_dir / 'report')])
    print(f'launcher: bag     {run_dir}')
    if make_report:
        print(f'launcher: report  {run_dir / "report"}')
    print(f'launcher: summary {run_dir / "summary.json"}')
    print_summary(summary, GRAPH_SUMMARY_KEYS)
    if summary['log_warnings']:
        print('launcher: warnings and errors in the logs: ' + ', '.join(
            f'{name} {count}' for name, count in summary['log_warnings'].items())
            + f' (see {run_dir / "logs"})')
    return print_verdict(summary, scenario.landing_tolerance_m)
