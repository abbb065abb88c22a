"""ROS 2 only: the lock keyed by ROS_DOMAIN_ID, and options ROS 2 does not have. (The tests of both
versions are tests/ros/test_backend.py and tests/ros/test_faults.py.)"""

from __future__ import annotations

import pytest

import robokin
from robokin.backends.ros.ros2 import Ros2Backend, domain_id


@pytest.fixture(scope="module")
def omx():
    return robokin.load("omx")


def test_the_ros2_backend_refuses_ros1_only_options(omx):
    with pytest.raises(robokin.InputError, match="command must be one of auto, action, topic for ROS 2"):
        Ros2Backend(omx, command="service")


def lock_of(robot, **options):
    lock = Ros2Backend(robot, **options).lock
    assert lock is not None
    return lock


# ---------------------------------------------------------------------- the lock
def test_the_lock_is_keyed_by_the_domain_and_the_controller(monkeypatch, omx):
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    unset = lock_of(omx)
    monkeypatch.setenv("ROS_DOMAIN_ID", " 00 ")
    zero = lock_of(omx)
    other_topic = lock_of(omx, trajectory_topic="/other_arm/joint_trajectory")
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    other_domain = lock_of(omx)
    assert unset.path == zero.path and domain_id() == "7"
    assert len({zero.path, other_topic.path, other_domain.path}) == 3
    assert zero.resource == "the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID 0"
    assert other_domain.resource == "the ROS controller /arm_controller/joint_trajectory on ROS_DOMAIN_ID 7"
    assert Ros2Backend(omx, read_only=True).lock is None


# ---------------------------------------------------------------------- discovery
def test_discovery_settings_write_a_profile_only_where_fast_dds_is_not_configured(monkeypatch, tmp_path):
    from robokin.backends.ros import rclpy_io

    for name in (*rclpy_io.FASTDDS_PROFILE_VARIABLES, "RMW_IMPLEMENTATION"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    rclpy_io.discovery_settings()
    written = tmp_path / "cache" / "robokin" / "fastdds-discovery.xml"
    assert rclpy_io.os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] == str(written)
    assert "<leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>" in written.read_text()
    # the user's own configuration, or another middleware, is left alone
    monkeypatch.setenv("FASTDDS_DEFAULT_PROFILES_FILE", "/theirs.xml")
    rclpy_io.discovery_settings()
    assert rclpy_io.os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] == "/theirs.xml"
    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE")
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
    rclpy_io.discovery_settings()
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in rclpy_io.os.environ
    monkeypatch.delenv("RMW_IMPLEMENTATION")
    (tmp_path / "DEFAULT_FASTDDS_PROFILES.xml").write_text("<dds/>")
    rclpy_io.discovery_settings()
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in rclpy_io.os.environ
