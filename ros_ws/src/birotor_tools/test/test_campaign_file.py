"""Campaign files, sampling, storage, resume and the executor seam (no ROS, no engine).

These tests pass a small plain worker through the executor seam (a thread pool); the engine's
own runs are in test_campaign_engine.py.
"""

from concurrent.futures import ThreadPoolExecutor
import json
from pathlib import Path
from types import SimpleNamespace
from unittest.mock import patch

import numpy as np
import pandas as pd
import pytest

from birotor_tools.campaign import (
    TIMING_COLUMNS,
    CampaignError,
    ensure_executor,
    format_tables,
    load_campaign,
    read_table,
    run_campaign,
    run_sample,
    wilson_interval,
    write_batch,
)
from birotor_tools.scenario import build_scenario

ROOT = Path(__file__).resolve().parents[4]

GOOD = """\
name: t
base: demo_inflight_failure
seed: 5
samples: 6
vary:
  fault.detection_latency_s: {uniform: [0.0, 0.3]}
  initial.position_m[2], mission.waypoints_m[0][2]: {uniform: [1.0, 2.0]}
  fault.motor: {choice: [1, 2, 3, 4]}
  seed: {integers: [0, 1000]}
grid:
  controller.emergency_law: [paper, momentum]
"""


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'c.yaml'
    path.write_text(text)
    return path


def _load(tmp_path: Path, text: str = GOOD):
    return load_campaign(_file(tmp_path, text), ROOT)


def _fake_runner(scenario):
    """Lands when detected within 150 ms; a made-up landing error from the values."""
    data = scenario.data
    latency = data['fault']['detection_latency_s']
    ok = latency < 0.15
    summary = {'landed': ok, 'landed_within_tolerance': ok, 'landing_error_m': latency,
               'max_tilt_deg': 10 * data['initial']['position_m'][2],
               'detection_latency_s': latency,   # a key the row has not heard of
               'mode_transitions': [{'t': 0.0}]}  # not a scalar: not a column
    if data['fault']['motor'] == 4 and data['controller']['emergency_law'] == 'paper':
        raise FloatingPointError('overflow in the law')
    return SimpleNamespace(summary=summary, sim_time_s=17.0, wall_time_s=0.0)


def fake_worker(task):
    return run_sample(task, runner=_fake_runner)


def test_an_underflow_is_not_a_failed_sample():
    """A product below the smallest double rounds to 0 (the graph's nodes fly on); an
    overflow still fails the sample."""
    def underflow(scenario):
        tiny = np.float64(1e-200) * np.float64(1e-200)
        return SimpleNamespace(summary={'landed': bool(tiny == 0.0)}, sim_time_s=1.0,
                               wall_time_s=0.0)

    def overflow(scenario):
        return SimpleNamespace(summary={'landed': bool(np.float64(1e200) * np.float64(1e200))},
                               sim_time_s=1.0, wall_time_s=0.0)

    task = ('run', 's000000', {}, str(ROOT / 'ros_ws' / 'campaigns'), str(ROOT))
    with patch('birotor_tools.campaign.build_scenario'), \
            patch('birotor_tools.campaign.resolve_hover'):
        row = run_sample(task, runner=underflow)
        assert row['error'] is None and row['landed'] is True
        row = run_sample(task, runner=overflow)
        assert 'FloatingPointError' in row['error']


@pytest.mark.parametrize('change, key', [
    (('name: t', 'name: t\nsamplez: 3'), 'samplez: unknown key'),
    (('fault.motor:', 'fault.motr:'), "vary.fault.motr: unknown scenario key 'motr'"),
    (('initial.position_m[2], ', 'initial.positon_m[2], '), 'initial.positon_m'),
    (('[0.0, 0.3]', '[0.3, 0.0]'), 'vary.fault.detection_latency_s.uniform: low'),
    (('{uniform: [0.0, 0.3]}', '{uniformly: [0.0, 0.3]}'),
     "vary.fault.detection_latency_s: unknown distribution 'uniformly'"),
    (('fault.detection_latency_s: {uniform: [0.0, 0.3]}',
      'fault.effectiveness: {uniform: [0.0, 1.5]}'), 'vary.fault.effectiveness: the value 1.5'),
    (('mission.waypoints_m[0][2]', 'mission.waypoints_m[7][2]'), 'index 7'),
    (('fault.motor: {choice: [1, 2, 3, 4]}', 'wind.velocity_mps[0]: {uniform: [0, 1]}'),
     'wind.velocity_mps'),
    (('fault.motor: {choice: [1, 2, 3, 4]}', 'fault.motor: {integers: [1.0, 4]}'),
     'vary.fault.motor.integers'),
    (('fault.motor: {choice: [1, 2, 3, 4]}', 'fault.motor: {choice: [1, 5]}'),
     'vary.fault.motor: the value 5'),
    (('[paper, momentum]', '[]'), 'grid.controller.emergency_law'),
    (('samples: 6', 'samples: 0'), 'samples'),
    (('base: demo_inflight_failure', 'base: no_such_scenario'), 'base'),
])
def test_a_bad_campaign_file_is_refused_naming_the_key(tmp_path, change, key):
    with pytest.raises(CampaignError, match=key.replace('[', r'\[').replace('.', r'\.')):
        _load(tmp_path, GOOD.replace(*change))


def test_samples_are_reproducible_from_the_id_and_the_file(tmp_path):
    a, b = _load(tmp_path), _load(tmp_path)
    assert a.size == 12
    for i in (0, 5, 11):
        assert a.sample(i).values == b.sample(i).values
        assert a.sample(i).run_id == b.sample(i).run_id
    # both grid cells see the same draws (paired), and differ in the grid key only
    first, second = a.sample(2).values, a.sample(8).values
    assert first.pop('controller.emergency_law') == 'paper'
    assert second.pop('controller.emergency_law') == 'momentum'
    assert first == second
    assert a.sample(2).data['initial']['position_m'][2] == \
        a.sample(2).data['mission']['waypoints_m'][0][2]
    other = _load(tmp_path, GOOD.replace('seed: 5', 'seed: 6'))
    assert other.sample(0).values != a.sample(0).values


def test_rows_parquet_and_summary_agree_and_failures_are_data(tmp_path):
    campaign = _load(tmp_path)
    out = tmp_path / 'out'
    with ThreadPoolExecutor(2) as pool:
        summary = run_campaign(campaign, out, pool, worker=fake_worker, progress=False)
    table = read_table(out).to_pandas()
    assert len(table) == summary['runs'] == 12
    assert int(table['landed_within_tolerance'].sum()) == summary['recovered']
    assert summary['recovery_rate'] == pytest.approx(summary['recovered'] / 12)
    assert summary['recovery_rate_ci95'] == pytest.approx(
        wilson_interval(summary['recovered'], 12))
    assert json.loads((out / 'summary.json').read_text())['runs'] == 12
    # the failing samples are rows with their traceback, not a dead campaign
    errors = table[table['error'].notna()]
    assert len(errors) == summary['errors'] > 0
    assert all('FloatingPointError' in e for e in errors['error'])
    assert set(errors['fault.motor']) == {4}
    # every varied value under its dotted key; extra scalar summary keys become columns
    for column in ('sample_id', 'controller.emergency_law', 'fault.detection_latency_s',
                   'initial.position_m[2]', 'fault.motor', 'seed', 'landing_error_m',
                   'detection_latency_s', 'wall_time_s'):
        assert column in table.columns
    assert 'mode_transitions' not in table.columns
    # one scenario file per sample that did not recover
    failing = sorted(p.stem for p in (out / 'failing').glob('*.yaml'))
    assert failing == sorted(table.loc[~table['landed_within_tolerance'], 'sample_id'])
    assert (out / 'report' / 'landing_error.png').is_file()
    assert (out / 'report' / 'heatmap_controller_emergency_law__fault_motor.png').is_file()


def test_a_column_empty_in_one_batch_takes_its_type_from_another(tmp_path):
    """A summary key that is None in every row of one batch (no detector decision in those
    samples) and a string in another still reads back as one table."""
    write_batch(tmp_path, [{'sample_id': 'a', 'detector_decision': None, 'motor': None}],
                [], 0)
    write_batch(tmp_path, [{'sample_id': 'b', 'detector_decision': 'FAILURE', 'motor': 2}],
                [], 1)
    table = read_table(tmp_path).to_pandas().sort_values('sample_id')
    assert pd.isna(table['detector_decision'].iloc[0])
    assert table['detector_decision'].iloc[1] == 'FAILURE'
    assert table['motor'].iloc[1] == 2 and pd.isna(table['motor'].iloc[0])


def test_resume_is_a_set_difference(tmp_path):
    campaign = _load(tmp_path)
    with ThreadPoolExecutor(2) as pool:
        run_campaign(campaign, tmp_path / 'whole', pool, worker=fake_worker, progress=False,
                     report=False)
        run_campaign(campaign, tmp_path / 'parts', pool, worker=fake_worker, progress=False,
                     limit=5, report=False)
        assert len(read_table(tmp_path / 'parts')) == 5
        seen = []

        def counting_worker(task):
            seen.append(task[1])
            return fake_worker(task)
        run_campaign(campaign, tmp_path / 'parts', pool, worker=counting_worker,
                     progress=False, report=False)
    assert len(seen) == 7  # only the samples not on disk

    def columns(t):
        t = t.drop(columns=list(TIMING_COLUMNS), errors='ignore')
        return t.sort_values('sample_id').reset_index(drop=True)
    whole = columns(read_table(tmp_path / 'whole').to_pandas())
    parts = columns(read_table(tmp_path / 'parts').to_pandas())
    pd.testing.assert_frame_equal(whole, parts[whole.columns])


def test_a_kill_loses_no_finished_row_the_journal_goes_into_the_results(tmp_path):
    """Rows reach the journal as they finish. A run killed before its batch was written
    (here: no batch written, the journal kept) leaves them there; the next run moves them
    into the results without flying those samples again, and drops the line the kill cut
    short."""
    campaign = _load(tmp_path)
    killed = tmp_path / 'killed'
    journal = killed / 'results.journal.jsonl'
    with ThreadPoolExecutor(2) as pool:
        run_campaign(campaign, tmp_path / 'whole', pool, worker=fake_worker, progress=False,
                     report=False)
        with patch('birotor_tools.campaign.write_batch'), \
                patch('birotor_tools.campaign.Journal.clear'), \
                patch('birotor_tools.campaign.finish'):
            run_campaign(campaign, killed, pool, worker=fake_worker, progress=False, limit=5,
                         report=False)
        lines = journal.read_text().splitlines()
        assert len(lines) == 5 and not (killed / 'results.parquet').exists()
        journal.write_text('\n'.join(lines) + '\n' + lines[0][:30])  # the kill's cut line
        seen = []

        def counting_worker(task):
            seen.append(task[1])
            return fake_worker(task)
        run_campaign(campaign, killed, pool, worker=counting_worker, progress=False,
                     report=False)
    assert len(seen) == campaign.size - 5 and not journal.exists()

    def columns(t):
        t = t.drop(columns=list(TIMING_COLUMNS), errors='ignore')
        return t.sort_values('sample_id').reset_index(drop=True)
    whole = columns(read_table(tmp_path / 'whole').to_pandas())
    again = columns(read_table(killed).to_pandas())
    pd.testing.assert_frame_equal(whole, again[whole.columns])


def test_an_output_dir_of_another_campaign_is_refused(tmp_path):
    campaign = _load(tmp_path)
    with ThreadPoolExecutor(1) as pool:
        run_campaign(campaign, tmp_path / 'out', pool, worker=fake_worker, progress=False,
                     limit=1, report=False)
        other = _load(tmp_path, GOOD.replace('seed: 5', 'seed: 9'))
        with pytest.raises(CampaignError, match='another campaign'):
            run_campaign(other, tmp_path / 'out', pool, worker=fake_worker, progress=False)


def test_the_executor_seam_takes_executors_and_refuses_the_rest():
    with ThreadPoolExecutor(1) as pool:
        assert ensure_executor(pool) == (pool, False)
    built, owned = ensure_executor(None, workers=1)
    assert owned
    built.shutdown()
    with pytest.raises(TypeError, match='concurrent.futures.Executor or a distributed.Client'):
        ensure_executor(object())


def test_wilson_interval():
    assert wilson_interval(0, 10) == pytest.approx([0.0, 0.27753], abs=1e-5)
    assert wilson_interval(5, 10) == pytest.approx([0.23659, 0.76341], abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx([0.72247, 1.0], abs=1e-5)


def test_fewer_samples_per_cell_are_the_same_draws(tmp_path):
    """campaign --samples N: draw k of a cell is the same scenario as in the whole file."""
    import dataclasses
    whole = _load(tmp_path)
    small = dataclasses.replace(whole, samples=2)
    assert small.size == 4 and small.digest != whole.digest
    for cell in range(2):
        for k in range(2):
            assert small.sample(cell * 2 + k).data == {
                **whole.sample(cell * 6 + k).data,
                'name': f't-s{cell * 2 + k:06d}'}


FAULT_FREE = """\
name: ff
base: ros_ws/campaigns/bases/fault_free_flight.yaml
seed: 2
samples: 8
vary:
  mismatch.mass_factor: {uniform: [0.9, 1.1]}
  seed: {integers: [0, 1000]}
"""


def _fault_free_runner(scenario):
    """No fault to recover from: never lands; seeds below 300 alarm once, one run raises."""
    seed = scenario.data['seed']
    if seed % 7 == 0:
        raise FloatingPointError('overflow in the detector')
    return SimpleNamespace(summary={'landed': False, 'landed_within_tolerance': False,
                                    'false_alarms': int(seed < 300),
                                    'detector_max_score': seed / 100.0},
                           sim_time_s=90.0, wall_time_s=0.0)


def test_a_fault_free_campaign_counts_false_alarms_not_recoveries(tmp_path):
    """Summary: false alarms, runs with one, hours flown, the largest score; failing/ holds
    the alarmed and the raising runs only (a fault-free run that did not land is fine); the
    report draws the score distribution, not recovery rates."""
    campaign = load_campaign(_file(tmp_path, FAULT_FREE), ROOT)
    out = tmp_path / 'out'
    with ThreadPoolExecutor(2) as pool:
        summary = run_campaign(
            campaign, out, pool, progress=False,
            worker=lambda task: run_sample(task, runner=_fault_free_runner))
    table = read_table(out).to_pandas()
    ran = table[table['error'].isna()]
    assert summary['false_alarms'] == int(ran['false_alarms'].sum()) == \
        int((ran['seed'] < 300).sum())
    assert summary['runs_with_false_alarms'] == summary['false_alarms']
    assert summary['false_alarm_runs'] == len(ran)
    assert summary['flight_hours'] == pytest.approx(90.0 * len(ran) / 3600.0)
    assert summary['detector_max_score'] == pytest.approx(ran['seed'].max() / 100.0)
    expected = set(table.loc[table['error'].notna() | (table['false_alarms'] > 0),
                             'sample_id'])
    assert expected and len(expected) < len(table)  # the draws hold both kinds
    assert {p.stem for p in (out / 'failing').glob('*.yaml')} == expected
    report = {p.name for p in (out / 'report').iterdir()}
    assert report == {'detector_max_score.png', 'false_alarms.md'}
    text = (out / 'report' / 'false_alarms.md').read_text()
    assert f"{summary['false_alarms']} false alarms in 8 runs" in text
    assert 'false alarms:' in format_tables(summary)


@pytest.mark.parametrize('path', sorted((ROOT / 'ros_ws' / 'campaigns').glob('*.yaml')),
                         ids=lambda p: p.stem)
def test_every_shipped_campaign_loads_and_its_first_and_last_samples_build(path):
    """What a campaign would fly is a valid scenario (no engine run)."""
    campaign = load_campaign(path, ROOT)
    for index in (0, campaign.size - 1):
        sample = campaign.sample(index)
        scenario = build_scenario(sample.data, campaign.base_path, ROOT)
        assert scenario.name == f'{campaign.name}-{sample.sample_id}'


def test_a_ctrl_c_outside_the_sample_loop_still_says_how_to_resume(tmp_path, capsys):
    """Ctrl-C can land after the loop (while the summary is written): exit 130 and the
    resume hint, not an empty message."""
    import birotor_tools.campaign as campaign_module

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt
    out = tmp_path / 'out'
    with patch.object(campaign_module, 'run_campaign', interrupted):
        code = campaign_module.main([str(_file(tmp_path, GOOD)), '--out', str(out),
                                     '--workers', '1', '--no-progress'])
    assert code == 130
    assert f'the rows in {out} are kept, the same command resumes it' in capsys.readouterr().err
