"""Campaigns through the in-process engine: kill and resume, pool and Dask, Parquet and
summary.json, a failing sample's scenario file (no ROS).

The samples are short (3 s of flight from the failure on, bases/failure_at_onset_state.yaml),
so that the file runs in tens of seconds; most of them do not recover, which gives failing/
something to hold.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from birotor_tools.campaign import (
    METRICS,
    TIMING_COLUMNS,
    load_campaign,
    make_executor,
    read_table,
    run_campaign,
    wilson_interval,
)
from birotor_tools.engine import run_scenario
from birotor_tools.scenario import load_scenario, resolve_hover

ROOT = Path(__file__).resolve().parents[4]
SAMPLES = 16  # enough that a kill lands before the last batch on an idle machine
CAMPAIGN = f"""\
name: short_onsets
base: {ROOT / 'ros_ws' / 'campaigns' / 'bases' / 'failure_at_onset_state.yaml'}
seed: 11
samples: {SAMPLES}
set:
  duration_s: 3.0
vary:
  fault.detection_latency_s: {{uniform: [0.0, 0.3]}}
  initial.position_m[2], mission.waypoints_m[0][2]: {{uniform: [1.0, 2.0]}}
  fault.motor: {{choice: [1, 2, 3, 4]}}
"""


def _rows(out: Path) -> pd.DataFrame:
    """The rows without the timings, in sample order."""
    table = read_table(out).to_pandas().drop(columns=list(TIMING_COLUMNS))
    return table.sort_values('sample_id').reset_index(drop=True)


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp('campaign')
    path = folder / 'short.yaml'
    path.write_text(CAMPAIGN)
    campaign = load_campaign(path, ROOT)
    handle = make_executor(2)
    try:
        summary = run_campaign(campaign, folder / 'pool', handle.executor, progress=False)
    finally:
        handle.close()
    return campaign, folder, summary


def _cli(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'birotor_tools.campaign', str(path),
                             '--out', str(out), '--workers', '1', '--no-progress', *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, 'BIROTOR_ROOT': str(ROOT)})


def test_the_parquet_rows_match_summary_json(reference):
    campaign, folder, summary = reference
    table = pd.read_parquet(folder / 'pool' / 'results.parquet')
    stored = json.loads((folder / 'pool' / 'summary.json').read_text())
    assert stored['runs'] == len(table) == SAMPLES == summary['runs']
    assert stored['errors'] == int(table['error'].notna().sum()) == 0
    recovered = int(table['landed_within_tolerance'].sum())
    assert stored['recovered'] == recovered
    assert stored['recovery_rate'] == pytest.approx(recovered / SAMPLES)
    assert stored['recovery_rate_ci95'] == pytest.approx(wilson_interval(recovered, SAMPLES))
    assert stored['sim_time_s'] == pytest.approx(table['sim_time_s'].sum())
    assert stored['campaign_text'] == campaign.text
    assert 'numpy' in stored['package_versions']
    for column in ('sample_id', 'seed', 'fault.detection_latency_s', 'initial.position_m[2]',
                   'fault.motor', *METRICS, 'wall_time_s', 'error'):
        assert column in table.columns, column
    assert table['sim_time_s'].gt(0).all()


def _wait_for_rows(process: subprocess.Popen, out: Path, more_than: int) -> None:
    deadline = time.monotonic() + 120
    while not (out / 'results.parquet').is_dir() or len(read_table(out)) <= more_than:
        assert process.poll() is None, process.stdout.read()
        assert time.monotonic() < deadline, f'not more than {more_than} rows in 120 s'
        time.sleep(0.05)


def test_a_killed_or_interrupted_campaign_resumes_to_the_same_rows(reference):
    """SIGKILL after the first batch, Ctrl-C (SIGINT) after the next, then the same command
    finishes the campaign: the rows of an uninterrupted run."""
    _campaign, folder, _summary = reference
    path, out = folder / 'short.yaml', folder / 'killed'
    process = _cli(path, out, '--no-report')
    _wait_for_rows(process, out, 0)
    process.send_signal(signal.SIGKILL)
    process.wait(30)
    killed_at = len(read_table(out))
    assert 1 <= killed_at < SAMPLES
    process = _cli(path, out, '--no-report')
    _wait_for_rows(process, out, killed_at)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=120)
    if process.returncode != 0:  # it may have finished before the signal arrived
        assert process.returncode == 130 and 'resumes' in output, output
    process = _cli(path, out)
    output, _ = process.communicate(timeout=300)
    assert process.returncode == 0, output
    assert 'recovered' in output and str(out / 'report') in output
    pd.testing.assert_frame_equal(_rows(out), _rows(folder / 'pool'))


def test_dask_local_gives_the_pools_rows(reference):
    campaign, folder, _summary = reference
    handle = make_executor(2, 'local')
    try:
        run_campaign(campaign, folder / 'dask', handle.executor, progress=False, report=False)
    finally:
        handle.close()
    pd.testing.assert_frame_equal(_rows(folder / 'dask'), _rows(folder / 'pool'))


def _periodic_callbacks(dask_worker):
    return {name: pc.callback_time for name, pc in dask_worker.periodic_callbacks.items()}


def _periodic_callbacks_of_scheduler(dask_scheduler):
    return _periodic_callbacks(dask_scheduler)


def test_dask_local_workers_run_without_the_profiler_and_with_a_slow_tick():
    """LOCAL_CLUSTER_CONFIG reaches the spawned workers (not only this process's scheduler)."""
    handle = make_executor(1, 'local')
    try:
        (callbacks,) = handle.executor.run(_periodic_callbacks).values()
        scheduler = handle.executor.run_on_scheduler(_periodic_callbacks_of_scheduler)
    finally:
        handle.close()
    assert 'profile' not in callbacks
    assert callbacks['tick'] == scheduler['tick'] == 1000  # ms


def test_a_failing_scenario_file_reproduces_its_samples_numbers(reference):
    _campaign, folder, _summary = reference
    table = _rows(folder / 'pool')
    failing = table[~table['landed_within_tolerance']]
    assert len(failing), 'the short campaign should hold a sample that did not recover'
    row = failing.iloc[0]
    scenario = load_scenario(folder / 'pool' / 'failing' / f"{row['sample_id']}.yaml", ROOT)
    resolve_hover(scenario)
    summary = run_scenario(scenario).summary
    for key in METRICS:
        expected = row[key]
        if pd.isna(expected):
            assert summary[key] is None, key
        else:
            assert summary[key] == expected, key
