"""CPU placement of a run's processes (cpu_placement.py): the plan, and that it is applied."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from birotor_tools import launcher, run_summary, supervision
from birotor_tools.cpu_placement import (
    CHAIN,
    GROUPS,
    affinity_preexec,
    plan_placement,
    read_affinity,
    recorder_batch_period_s,
    usable_cpus,
)

LINUX = hasattr(os, 'sched_setaffinity')


def test_two_cpus_separate_puts_the_chain_on_the_first():
    placement = plan_placement('auto', {0, 1}, 'separate')
    assert placement.cpus == {
        'simulator': {0}, 'controller': {0},
        'mode_manager': {1}, 'planner': {1}, 'recorder': {1}, 'launcher': {1}}
    assert 'simulator+controller on CPU 0' in placement.reason


def test_two_cpus_composed_puts_the_container_alone():
    placement = plan_placement('auto', [5, 2], 'composed')  # any two CPU numbers, any order
    assert placement.cpus == {'flight_software': {5}, 'simulator': {2}, 'recorder': {2},
                              'launcher': {2}}
    assert placement.reason == ('2 usable CPUs: simulator+recorder+launcher on CPU 2, '
                                'flight_software on CPU 5')


@pytest.mark.parametrize('available', [{0}, {0, 1, 2}, set(range(8)), None],
                         ids=['1-cpu', '3-cpus', '8-cpus', 'no-affinity'])
def test_auto_pins_nothing_it_was_not_measured_on(available):
    placement = plan_placement('auto', available, 'separate')
    assert placement.cpus == {}
    assert 'left to the kernel' in placement.reason
    assert placement.cpus_of('simulator') is None


def test_none_never_pins():
    placement = plan_placement('none', {0, 1}, 'separate')
    assert placement.cpus == {}
    assert placement.as_dict() == {'policy': 'none', 'planned': {},
                                   'reason': '--cpu-placement none: left to the kernel'}


@pytest.mark.parametrize(('policy', 'layout', 'message'), [
    ('fast', 'separate', "cpu placement 'fast'"),
    ('auto', 'stacked', "process layout 'stacked'"),
])
def test_bad_policy_or_layout_is_refused(policy, layout, message):
    with pytest.raises(ValueError, match=message):
        plan_placement(policy, {0, 1}, layout)


@pytest.mark.parametrize('layout', ['separate', 'composed'])
def test_every_process_the_launcher_starts_has_a_place(layout):
    """The groups name exactly the processes of the layout (a new process must be placed)."""
    nodes = set(launcher.FLIGHT_SOFTWARE) if layout == 'separate' else {'flight_software'}
    started = nodes | {'simulator', 'recorder', 'launcher'}
    first, second = GROUPS[layout]
    assert set(first) | set(second) == started
    assert not set(first) & set(second)
    assert set(CHAIN[layout]) <= started
    assert started - {'launcher'} <= set(supervision.EXECUTABLES)


@pytest.mark.skipif(not LINUX, reason='CPU affinity is Linux only')
def test_preexec_pins_every_thread_of_the_child():
    cpu = min(usable_cpus())
    code = ('import os, threading; t = threading.Thread(target=lambda: None); t.start(); '
            't.join(); print(sorted(os.sched_getaffinity(0)))')
    called = []
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, preexec_fn=affinity_preexec(frozenset({cpu}),
                                                                 lambda: called.append(1)))
    assert out.stdout.strip() == str([cpu])
    assert not called  # `then` ran in the child, not here


@pytest.mark.skipif(not LINUX, reason='CPU affinity is Linux only')
def test_a_refused_cpu_set_leaves_the_child_running_where_it_was():
    code = 'import os; print(sorted(os.sched_getaffinity(0)))'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, preexec_fn=affinity_preexec(frozenset({4095})))
    assert out.stdout.strip() == str(sorted(usable_cpus()))


@pytest.mark.skipif(not LINUX, reason='CPU affinity is Linux only')
def test_read_affinity_reads_every_thread():
    assert set(read_affinity(os.getpid())) <= usable_cpus()
    assert read_affinity(2 ** 22 + 12345) is None  # no such process


@pytest.mark.parametrize(('policy', 'available', 'layout', 'period'), [
    ('auto', {0, 1}, 'separate', 0.0),      # the recorder has a CPU apart from the chain
    ('auto', {0, 1}, 'composed', 0.005),    # it shares the simulator's CPU
    ('none', {0, 1}, 'separate', 0.005),    # the kernel places it
    ('auto', {0, 1, 2, 3}, 'separate', 0.005),
])
def test_the_recorder_batches_only_beside_the_chain(policy, available, layout, period):
    assert recorder_batch_period_s(plan_placement(policy, available, layout), layout) == period


def test_the_summary_record_warns_where_a_process_ran_elsewhere(capsys):
    placement = plan_placement('auto', {0, 1}, 'separate')
    applied = {name: sorted(cpus) for name, cpus in placement.cpus.items()}
    applied['planner'] = [0, 1]  # not where it was planned
    record = run_summary.cpu_placement_record(placement, applied, 0.0)
    assert record['planned']['planner'] == [1] and record['applied']['planner'] == [0, 1]
    assert record['recorder_batch_period_s'] == 0.0 and record['policy'] == 'auto'
    err = capsys.readouterr().err
    assert err.strip() == 'launcher: warning: planner ran on CPUs [0, 1], planned [1]'
