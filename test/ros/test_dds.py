"""The package's Fast DDS profile: found, valid for Fast DDS, never forced on a user's choice."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from vtol_tracking.ros.dds import PROFILE_VARIABLES, profile_env, profile_path

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_the_profile_sets_a_100_ms_heartbeat_on_the_default_writer():
    root = ET.parse(profile_path()).getroot()
    writer = root.find('f:data_writer', NS)
    assert writer.get('is_default_profile') == 'true'
    hb = writer.find('f:times/f:heartbeatPeriod', NS)
    assert (
        int(hb.find('f:sec', NS).text) == 0 and int(hb.find('f:nanosec', NS).text) == 100_000_000
    )


def test_profile_env_points_fast_dds_at_the_profile():
    env = profile_env({'PATH': '/usr/bin'})
    assert env == {'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile_path())}


@pytest.mark.parametrize(
    'user',
    [
        {PROFILE_VARIABLES[0]: '/etc/mine.xml'},
        {PROFILE_VARIABLES[1]: '/etc/mine.xml'},
        {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'},
    ],
)
def test_a_users_own_profile_or_middleware_is_left_alone(user):
    assert profile_env(user) == {}


_PUBLISH = """
import rclpy
from std_msgs.msg import Empty
rclpy.init()
node = rclpy.create_node('profile_check')
pub = node.create_publisher(Empty, 'profile_check', 10)
pub.publish(Empty())
node.destroy_node()
rclpy.shutdown()
print('published')
"""


def _publish_with(ros_env, profile) -> str:
    env = dict(ros_env, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile))
    p = subprocess.run(
        [sys.executable, '-c', _PUBLISH], env=env, capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 0, p.stderr
    return p.stdout + p.stderr


def test_fast_dds_loads_the_profile_without_complaint(ros_env):
    out = _publish_with(ros_env, profile_path())
    assert 'published' in out and 'XMLPARSER' not in out and 'Error' not in out, out


def test_fast_dds_complains_about_a_broken_profile(ros_env, tmp_path):
    """The check above can fail: Fast DDS reports what it cannot parse."""
    bad = tmp_path / 'bad.xml'
    bad.write_text(
        profile_path()
        .read_text()
        .replace('<nanosec>100000000</nanosec>', '<nanosec>soon</nanosec>')
    )
    assert 'XMLPARSER' in _publish_with(ros_env, bad)
