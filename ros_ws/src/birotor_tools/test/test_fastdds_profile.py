"""The Fast DDS profile of the workspace (ros_ws/config/fastdds_discovery.xml): env.sh sets
it, and Fast DDS parses it without an error (a broken copy shows that the check can fail)."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

from birotor_testing import child_environment

ROOT = Path(__file__).resolve().parents[4]
PROFILE = ROOT / 'ros_ws' / 'config' / 'fastdds_discovery.xml'
MAKE_A_PUBLISHER = (
    'import rclpy; rclpy.init(); from rclpy.node import Node; from std_msgs.msg import String; '
    "node = Node('profile_check'); node.create_publisher(String, 'profile_check', 10); "
    "print('created', flush=True); node.destroy_node(); rclpy.shutdown()")


def _participant_and_publisher(profile: Path) -> subprocess.CompletedProcess:
    env = child_environment({'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile)})
    return subprocess.run([sys.executable, '-c', MAKE_A_PUBLISHER], env=env,
                          capture_output=True, text=True, timeout=60)


def test_env_sh_points_fast_dds_at_the_profile():
    env = {k: v for k, v in os.environ.items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    out = subprocess.run(['bash', '-c', f'set -u; source {ROOT}/ros_ws/env.sh >/dev/null; '
                          'echo "$FASTRTPS_DEFAULT_PROFILES_FILE"'],
                         env=env, capture_output=True, text=True, timeout=60).stdout
    assert Path(out.strip()) == PROFILE


@pytest.mark.parametrize('broken', [False, True], ids=['shipped', 'broken-copy'])
def test_fast_dds_parses_the_profile(tmp_path, broken):
    profile = PROFILE
    if broken:
        profile = tmp_path / 'broken.xml'
        profile.write_text(PROFILE.read_text().replace('<nanosec>200000000</nanosec>',
                                                       '<nanosec>soon</nanosec>'))
    result = _participant_and_publisher(profile)
    assert 'created' in result.stdout, result.stderr
    output = result.stdout + result.stderr  # Fast DDS logs its errors to stdout
    assert ('XMLPARSER' in output) == broken, output
