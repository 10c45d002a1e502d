"""Every package.xml declares what its code imports, with keys rosdep can resolve.

The imports of each package's Python code (its module folder and scripts: run dependencies;
its test/ folder: test dependencies) are read with ast and mapped to the rosdep key that
installs them; the package must declare each (depend / exec_depend, or test_depend for
test-only imports). Keys that rosdistro does not define are in ros_ws/rosdep.yaml, and each
of those names a PyPI package that requirements-py.txt pins, so that rosdep and pip install
the same thing.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[4]
PACKAGES = {
    'birotor_msgs': ROOT / 'birotor_msgs',
    'birotor_node_kit': ROOT / 'birotor_node_kit',
    'birotor_sim': ROOT / 'birotor_sim',
    'birotor_control': ROOT / 'birotor_control',
    'birotor_planner': ROOT / 'birotor_planner',
    'birotor_tools': ROOT / 'ros_ws' / 'src' / 'birotor_tools',
}
# Python modules of the workspace's own packages, by the package that installs them.
OWN_MODULES = {'birotor_msgs_py': 'birotor_msgs', 'birotor_msgs': 'birotor_msgs',
               **{name: name for name in PACKAGES if name != 'birotor_msgs'}}
# Third-party and ROS modules -> the rosdep key that installs them.
KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib', 'pandas': 'python3-pandas',
    'pytest': 'python3-pytest', 'tqdm': 'python3-tqdm', 'websockets': 'python3-websockets',
    'mcap': 'python3-mcap-pip', 'mcap_ros2': 'mcap-ros2-support',
    'pyarrow': 'python3-pyarrow-pip', 'dask': 'python3-distributed-pip',
    'distributed': 'python3-distributed-pip', 'foxglove': 'python3-foxglove-sdk-pip',
    'rosbags': 'python3-rosbags-pip',
}
ROS_MODULES = {'rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'nav_msgs',
               'geometry_msgs', 'sensor_msgs', 'visualization_msgs', 'diagnostic_msgs',
               'rosgraph_msgs', 'ament_index_python', 'rosidl_parser', 'rosidl_runtime_py'}
# Test helpers on pytest's pythonpath (test_support/), not installed with any package.
TEST_SUPPORT = {path.stem for path in (ROOT / 'test_support').glob('*.py')}


def _imports(files: list[Path]) -> set[str]:
    names: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split('.')[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names


def _key(module: str) -> str | None:
    """The rosdep key of an imported module; None for the standard library."""
    if module in sys.stdlib_module_names or module == '__future__':
        return None
    if module in OWN_MODULES:
        return OWN_MODULES[module]
    if module in ROS_MODULES:
        return module
    return KEYS.get(module, f'<no key known for module {module!r}>')


def _declared(package_dir: Path) -> tuple[set[str], set[str]]:
    """(run keys, test keys) of package.xml."""
    root = ET.parse(package_dir / 'package.xml').getroot()
    run = {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}
    test = {e.text.strip() for e in root.iter('test_depend')}
    return run, test


def _code(package_dir: Path, name: str) -> tuple[list[Path], list[Path]]:
    """(run files, test files) of a package."""
    module_dirs = [package_dir / name, package_dir / 'birotor_msgs_py']
    run = [p for d in module_dirs if d.is_dir() for p in d.rglob('*.py')]
    test = sorted((package_dir / 'test').rglob('*.py'))
    return run, test


@pytest.mark.parametrize('name', sorted(PACKAGES))
def test_package_xml_declares_every_import(name):
    package_dir = PACKAGES[name]
    run_files, test_files = _code(package_dir, name)
    run_keys, test_keys = _declared(package_dir)
    assert run_files, f'{name}: no Python code found'
    local_tests = {path.stem for path in test_files}  # the test folder's own modules
    needed_run = {_key(m) for m in _imports(run_files)} - {None, name}
    needed_test = {_key(m) for m in _imports(test_files) - TEST_SUPPORT - local_tests} - {
        None, name}
    missing_run = needed_run - run_keys
    assert not missing_run, f'{name}/package.xml lacks run keys {sorted(missing_run)}'
    missing_test = needed_test - run_keys - test_keys
    assert not missing_test, f'{name}/package.xml lacks test keys {sorted(missing_test)}'


def _pins() -> set[str]:
    names = set()
    for line in (ROOT / 'requirements-py.txt').read_text().splitlines():
        line = line.split('#')[0].strip()
        if line:
            names.add(re.split(r'[<>=!~\[; ]', line, maxsplit=1)[0].lower())
    return names


def test_the_project_rosdep_keys_are_used_and_pinned_on_pypi():
    rules = yaml.safe_load((ROOT / 'ros_ws' / 'rosdep.yaml').read_text())
    used = set()
    for package_dir in PACKAGES.values():
        run, test = _declared(package_dir)
        used |= run | test
    assert set(rules) <= used, f'unused keys in ros_ws/rosdep.yaml: {set(rules) - used}'
    assert {k for k in KEYS.values() if k.endswith('-pip')} - {'python3-rosbags-pip'} <= set(
        rules), 'a -pip key of the project is not defined in ros_ws/rosdep.yaml'
    pins = _pins()
    for key, platforms in rules.items():
        assert set(platforms) >= {'debian', 'ubuntu'}, key
        for platform, rule in platforms.items():
            packages = rule['pip']['packages']
            assert packages and {p.lower() for p in packages} <= pins, (key, platform)
