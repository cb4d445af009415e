"""launch_testing: live.launch.py starts synthesis_node, which streams ``body`` at 30 Hz.

Runs where `launch_testing` (with `launch` and `launch_ros`) is installed, e.g.
``launch_test test/test_launch_testing.py`` or pytest with launch_testing's
plugin, against an installed demos_ros (the launch file is found in the ament
index). `launch_testing` is not on any package registry, so in a pip-only
environment the whole module is skipped with that reason. launch_testing's
pytest plugin (3.7) needs pytest < 8.4.

The launch file is included as a user runs it (``rviz:=false``); a scene cloud
is published so the node has something to perceive. The rate comes from the
launch file's parameter file: the node's diagnostics report a 30 Hz target.
The stream itself is checked on what load cannot change (frames in ``map``,
frame indices in order, header stamps increasing and never faster than 30 Hz)
and on a loose count of frames in a window of wall time: a node sharing a
loaded machine runs below 30 Hz, and that must not fail the test (speed is
measured by the benchmarks under bench/).
"""
from __future__ import annotations

import time
import unittest

import pytest

launch_testing = pytest.importorskip(
    "launch_testing",
    reason="launch_testing is not installed (it is not on PyPI; install ros-<distro>-launch-testing "
           "and launch-testing-ros with ROS 2 to run these tests)")
launch = pytest.importorskip("launch", reason="launch is not installed")
launch_ros = pytest.importorskip("launch_ros", reason="launch_ros is not installed")

import launch.actions  # noqa: E402
import launch.substitutions  # noqa: E402
import launch_testing.actions  # noqa: E402
import launch_testing.asserts  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from launch.launch_description_sources import PythonLaunchDescriptionSource  # noqa: E402
from launch_ros.substitutions import FindPackageShare  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from demos_ros.msg import BodyFrame  # noqa: E402
from demos_ros.ros import qos  # noqa: E402
from demos_ros.ros.pointcloud2 import create_cloud  # noqa: E402

RATE_HZ = 30.0                 # rate_hz in config/ros/synthesis_node.yaml (paper: 30 FPS)
MIN_RATE_HZ = 5.0              # loose floor of the stream on a loaded machine (as test_synthesis_node)
WINDOW_S = 5.0


@pytest.mark.launch_test
def generate_test_description():
    live = launch.actions.IncludeLaunchDescription(
        PythonLaunchDescriptionSource(
            launch.substitutions.PathJoinSubstitution([FindPackageShare("demos_ros"), "launch", "live.launch.py"])),
        launch_arguments={"rviz": "false", "cloud": "/cloud"}.items(),
    )
    return launch.LaunchDescription([live, launch_testing.actions.ReadyToTest()]), {}


def floor_cloud(stamp) -> PointCloud2:
    """A 10 m x 10 m floor of points, 5 cm apart, in ``map``."""
    g = np.arange(-5.0, 5.0, 0.05)
    x, y = np.meshgrid(g, g)
    xyz = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)  # (N, 3)
    return create_cloud(Header(frame_id="map", stamp=stamp), xyz)


class TestBodyStream(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        rclpy.init()
        cls.node = rclpy.create_node("body_stream_probe")

    @classmethod
    def tearDownClass(cls):
        cls.node.destroy_node()
        rclpy.shutdown()

    def test_body_is_published_at_30_hz(self):
        bodies: list[BodyFrame] = []
        diagnostics: list[DiagnosticArray] = []
        self.node.create_subscription(BodyFrame, "/body", bodies.append, qos.sensor_data(depth=100))
        self.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, qos.reliable(depth=10))
        cloud_pub = self.node.create_publisher(PointCloud2, "/cloud", qos.reliable(depth=2))
        next_cloud = 0.0

        def spin_until(done, timeout_s: float) -> None:
            nonlocal next_cloud
            end = time.monotonic() + timeout_s
            while time.monotonic() < end and not done():
                if time.monotonic() >= next_cloud:
                    cloud_pub.publish(floor_cloud(self.node.get_clock().now().to_msg()))
                    next_cloud = time.monotonic() + 0.1
                rclpy.spin_once(self.node, timeout_sec=0.01)

        spin_until(lambda: bool(bodies), 120.0)          # the node loads its networks first
        self.assertTrue(bodies, "no BodyFrame on /body within 120 s")
        bodies.clear()
        spin_until(lambda: False, WINDOW_S)
        self.assertGreater(len(bodies), MIN_RATE_HZ * WINDOW_S, f"{len(bodies)} bodies in {WINDOW_S} s")
        self.assertTrue(all(m.header.frame_id == "map" for m in bodies))
        indices = [m.frame_index for m in bodies if m.body_id == bodies[0].body_id]
        self.assertEqual(indices, sorted(indices))
        stamps = np.unique([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in bodies])  # (F,)
        # a timer tick is at most one period late and is not made up twice, so over the window the
        # stamps are never denser than 30 Hz (one period of slack for the window's ends)
        self.assertLessEqual(len(stamps) - 2, RATE_HZ * (stamps[-1] - stamps[0]),
                             f"{len(stamps)} stamps in {stamps[-1] - stamps[0]:.3f} s")

        spin_until(lambda: any(s.name.endswith(": synthesis") for a in diagnostics for s in a.status), 5.0)
        main = [s for a in diagnostics for s in a.status if s.name.endswith(": synthesis")]
        self.assertTrue(main, "no synthesis status on /diagnostics")
        values = {kv.key: kv.value for kv in main[-1].values}
        self.assertEqual(float(values["rate_hz_target"]), RATE_HZ, values)


@launch_testing.post_shutdown_test()
class TestShutdown(unittest.TestCase):

    def test_nodes_exit_cleanly(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info, allowable_exit_codes=[0, -2, -15])
