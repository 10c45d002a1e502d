"""The node container: several birotor nodes in one process, one executor, spin_node's codes."""

from __future__ import annotations

import pytest

from birotor_node_kit.processes import executable_path
from birotor_testing import NodeProcess
from birotor_tools import container


def container_process(nodes: list[str], parameters: dict | None = None) -> NodeProcess:
    args = ['--ros-args']
    for name, value in (parameters or {}).items():
        args += ['-p', f'{name}:={value}']
    return NodeProcess('birotor_tools', 'container', command=[
        executable_path('birotor_tools', 'container'), *nodes, *args])


def test_node_classes_in_order():
    classes = container.node_classes(['planner', 'controller'])
    assert [c.__name__ for c in classes] == ['PlannerNode', 'ControllerNode']


@pytest.mark.parametrize(('names', 'message'), [
    ([], 'no node named'),
    (['planner', 'pilot'], "unknown node 'pilot'"),
    (['planner', 'planner'], "node 'planner' named twice"),
])
def test_bad_node_lists_are_refused(names, message):
    with pytest.raises(ValueError, match=message):
        container.node_classes(names)


def test_container_cli_refuses_an_unknown_node(capsys):
    assert container.main(['container', 'pilot', '--ros-args']) == 2
    assert "unknown node 'pilot'" in capsys.readouterr().err


def test_flight_software_in_one_process_starts_and_stops_cleanly():
    with container_process(['mode_manager', 'planner', 'controller'],
                           {'use_sim_time': 'true'}) as process:
        for ready in ('mode manager ready', 'planner ready', 'controller ready'):
            process.wait_for_output(ready)
        code = process.stop()
    process.assert_exit(0, code)


def test_a_bad_parameter_of_one_node_ends_the_container_with_exit_2():
    with container_process(['mode_manager', 'controller'], {'input_sync': 'sometimes'}) \
            as process:
        code = process.wait_exit(30.0)  # it ends by itself
    process.assert_exit(2, code)
    assert "parameter 'input_sync'" in process.stderr()
