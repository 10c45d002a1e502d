"""The CPU wake-up latency request (cpu_latency.py), against a stand-in for the device file."""

from __future__ import annotations

import struct

import pytest

from birotor_tools.cpu_latency import DEFAULT_POLICY, POLICIES, request_cpu_latency


def test_lockstep_hold_holds_zero_while_open_and_ends_on_release(tmp_path):
    device = tmp_path / 'cpu_dma_latency'
    request = request_cpu_latency('hold', lockstep=True, device=device)
    assert request.held and request.latency_us == 0
    assert struct.unpack('=i', device.read_bytes()) == (0,)  # the kernel's binary form
    handle = request._file
    assert handle is not None and not handle.closed  # the request lasts while it is open
    request.release()
    assert handle.closed and request._file is None
    request.release()  # idempotent: the launcher's finally may run after an early release
    assert request.as_dict() == {'policy': 'hold', 'held': True, 'latency_us': 0,
                                 'reason': request.reason}


def test_other_latencies_are_written_as_a_native_s32(tmp_path):
    device = tmp_path / 'cpu_dma_latency'
    request = request_cpu_latency('hold', lockstep=True, device=device, latency_us=20)
    assert struct.unpack('=i', device.read_bytes()) == (20,)
    request.release()


@pytest.mark.parametrize(('policy', 'lockstep', 'why'), [
    ('none', True, '--cpu-latency none'),
    ('hold', False, 'real time'),
])
def test_not_requested_leaves_the_device_alone(tmp_path, policy, lockstep, why):
    device = tmp_path / 'cpu_dma_latency'
    request = request_cpu_latency(policy, lockstep=lockstep, device=device)
    assert not request.held and why in request.reason
    assert not device.exists()
    assert request.as_dict()['latency_us'] is None
    request.release()


def test_a_device_that_cannot_be_opened_is_a_reason_not_an_error(tmp_path):
    missing = tmp_path / 'no' / 'cpu_dma_latency'
    request = request_cpu_latency('hold', lockstep=True, device=missing)
    assert not request.held
    assert str(missing) in request.reason and 'No such file' in request.reason
    directory = request_cpu_latency('hold', lockstep=True, device=tmp_path)
    assert not directory.held and 'directory' in directory.reason


def test_the_default_is_opt_in_none():
    # A machine-wide power setting is never changed unless asked for (--cpu-latency hold).
    assert DEFAULT_POLICY == 'none' and set(POLICIES) == {'none', 'hold'}


@pytest.mark.parametrize('arguments', [
    {'policy': 'always', 'lockstep': True},
    {'policy': 'auto', 'lockstep': True},
    {'policy': 'hold', 'lockstep': True, 'latency_us': -1},
    {'policy': 'hold', 'lockstep': True, 'latency_us': 2 ** 31},
])
def test_bad_arguments_are_refused(tmp_path, arguments):
    with pytest.raises(ValueError):
        request_cpu_latency(device=tmp_path / 'cpu_dma_latency', **arguments)
