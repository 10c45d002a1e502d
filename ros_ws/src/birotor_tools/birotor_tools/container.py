r"""``container``: several birotor nodes in one process and one executor (manual composition).

    ros2 run birotor_tools container controller mode_manager planner \
        --ros-args --params-file A.yaml --params-file B.yaml ...

rclpy has no component container (rclcpp_components' is C++), so this is the small part of
one the project needs: the nodes are made from their classes, added to one
StaticSingleThreadedExecutor and spun together, with spin_node's exit codes (2 for a bad
parameter, 3 for a fatal node error) and clean Ctrl-C. Each node reads its own section of the
params files (they are keyed by node name), so the files of the separate processes serve
unchanged. When several nodes have a callback ready, those of the node named first run first
(name the most time-critical node first: the controller).

Why: every message between processes costs a delivery (a wake-up of the reader's
middleware thread and executor); between nodes of one process Fast DDS hands it over
directly. The three flight-software nodes in one container run the main demo about a third
faster in lock-step (docs/performance.md). The scenario launcher does this with
``--compose``; by default every node is its own process, as `ros2 run` starts it.
"""

from __future__ import annotations

import importlib
import sys

#: The nodes a container can hold: name -> (module, class).
NODE_CLASSES = {
    'simulator': ('birotor_sim.sim_node', 'SimulatorNode'),
    'mode_manager': ('birotor_control.mode_manager_node', 'ModeManagerNode'),
    'controller': ('birotor_control.controller_node', 'ControllerNode'),
    'planner': ('birotor_planner.planner_node', 'PlannerNode'),
}

USAGE = ('usage: container NODE [NODE ...] [--ros-args ...]\n'
         f'  NODE: one of {", ".join(NODE_CLASSES)} (each at most once)')


def node_classes(names: list[str]) -> list[type]:
    """The classes of the named nodes, in order; ValueError naming a bad or repeated one."""
    if not names:
        raise ValueError('no node named')
    classes = []
    for name in names:
        if name not in NODE_CLASSES:
            raise ValueError(f'unknown node {name!r}')
        if names.count(name) > 1:
            raise ValueError(f'node {name!r} named twice')
        module, attribute = NODE_CLASSES[name]
        classes.append(getattr(importlib.import_module(module), attribute))
    return classes


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_tools container NODE...``: spin the nodes together; the exit code."""
    argv = sys.argv if args is None else args
    cut = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    try:
        classes = node_classes(argv[1:cut])
    except ValueError as error:
        print(f'container: {error}\n{USAGE}', file=sys.stderr)
        return 2
    from birotor_node_kit.node_support import spin_nodes
    return spin_nodes(classes, [argv[0], *argv[cut:]])


if __name__ == '__main__':
    raise SystemExit(main())
