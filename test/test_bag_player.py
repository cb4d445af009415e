"""bag_player plays a rosbag2 bag (MCAP and sqlite3) with its recorded types, values, order, timing and /clock.

The bags are written here with rosbags (a PointCloud2 topic and a demos_ros
BodyFrame topic, serialized by rclpy); the player runs as its own process
(as `ros2 run` starts it) and this process subscribes.
"""
from __future__ import annotations

import os
import random
import sys
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.msg import BodyFrame
from demos_ros.ros import qos
from demos_ros.ros.bag_player import BagError, bag_topics, message_class, open_bag
from demos_ros.ros.bag_types import project_typestore
from demos_ros.ros.body_msgs import frames_to_msgs
from demos_ros.ros.pointcloud2 import create_cloud, read_points
from test_body_messages import random_frames

import ros_processes

PREFIX = f"/bag_test_{os.getpid()}_{random.randrange(1 << 30)}"
CLOUD, BODY = f"{PREFIX}/cloud", f"{PREFIX}/body"
T0 = 1_700_000_000 * 1_000_000_000          # bag start (ns)
BODY_PERIOD = 33_333_333                     # 30 Hz
CLOUD_PERIOD = 100_000_000                   # 10 Hz
N_BODY, N_CLOUD = 30, 10                     # 1 s of recording


def cloud_points(k: int) -> np.ndarray:
    return np.random.default_rng(k).uniform(-2, 2, size=(300 + k, 3)).astype(np.float32)  # (N, 3)


def write_bag(path, storage) -> list:
    """1 s of 10 Hz clouds and 30 Hz BodyFrames; returns the BodyFrame messages written."""
    store = project_typestore()
    bodies = frames_to_msgs(random_frames(N_BODY, seed=4), Time(sec=T0 // 1_000_000_000), "map", "demos_0")
    with Writer(path, version=9, storage_plugin=storage) as w:
        c_cloud = w.add_connection(CLOUD, "sensor_msgs/msg/PointCloud2", typestore=store)
        c_body = w.add_connection(BODY, "demos_ros/msg/BodyFrame", typestore=store)
        records = [(T0 + k * CLOUD_PERIOD, c_cloud,
                    create_cloud(Header(frame_id="map", stamp=Time(sec=k)), cloud_points(k))) for k in range(N_CLOUD)]
        records += [(T0 + k * BODY_PERIOD, c_body, m) for k, m in enumerate(bodies)]
        for stamp, conn, msg in sorted(records, key=lambda r: r[0]):
            w.write(conn, stamp, serialize_message(msg))
    return bodies


def play(bag, *params: str, timeout: float = 40.0):
    """Run the player on ``bag``; (clouds, bodies with wall receive times and the sim time of a
    ``use_sim_time`` node at their receipt (ns), clock values (ns), exit code, log)."""
    clouds, bodies, clocks = [], [], []
    proc = ros_processes.start([sys.executable, "-m", "demos_ros.ros.bag_player", "--ros-args",
                                "-p", f"bag:={bag}", "-p", "delay:=0.3", "-p", "wait_for_subscribers:=true", *params])
    try:
        with rclpy.init():
            node = Node("bag_observer", parameter_overrides=[Parameter("use_sim_time", value=True)])
            sim_now = lambda: node.get_clock().now().nanoseconds  # noqa: E731
            node.create_subscription(PointCloud2, CLOUD, clouds.append, qos.reliable(depth=50))
            node.create_subscription(BodyFrame, BODY, lambda m: bodies.append((time.monotonic(), m, sim_now())),
                                     qos.reliable(depth=100))
            node.create_subscription(Clock, "/clock", lambda c: clocks.append(
                c.clock.sec * 1_000_000_000 + c.clock.nanosec), qos.sensor_data(depth=100))
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and proc.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.05)
            for _ in range(20):                       # what arrived just before the player exited
                rclpy.spin_once(node, timeout_sec=0.01)
            node.destroy_node()
    finally:
        code = proc.stop()
    return clouds, bodies, clocks, code, proc.log()


def assert_body_equal(got: BodyFrame, sent: BodyFrame) -> None:
    assert (got.body_id, got.frame_index, got.state) == (sent.body_id, sent.frame_index, sent.state)
    np.testing.assert_array_equal(got.body_pose_latent, sent.body_pose_latent)
    np.testing.assert_array_equal(got.root_orient_6d, sent.root_orient_6d)
    np.testing.assert_array_equal(np.asarray(got.joints), np.asarray(sent.joints))
    assert got.root_pose.position.x == sent.root_pose.position.x


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3], ids=["mcap", "sqlite3"])
def test_every_topic_is_played_in_order_with_its_values_timing_and_clock(tmp_path, storage):
    sent = write_bag(tmp_path / "bag", storage)
    clouds, bodies, clocks, code, log = play(tmp_path / "bag")
    assert code == 0 and "ended: 40 messages published" in log, log
    assert [m.frame_index for _, m, _ in bodies] == [m.frame_index for m in sent], log
    for (_, got, _), msg in zip(bodies, sent):
        assert_body_equal(got, msg)
    assert len(clouds) == N_CLOUD
    for k, c in enumerate(clouds):
        assert c.header.stamp.sec == k and c.header.frame_id == "map"
        np.testing.assert_array_equal(read_points(c).xyz(), cloud_points(k))
    # recorded spacing: 14 periods of 1/30 s between body frames 15 and 29 (the second half, clear of
    # start-up effects on a loaded machine)
    span = bodies[-1][0] - bodies[15][0]
    assert span == pytest.approx((N_BODY - 16) * BODY_PERIOD * 1e-9, rel=0.25)
    # /clock carries bag time: it never goes back and covers the recording
    assert clocks and np.all(np.diff(clocks) >= 0)
    assert clocks[0] >= T0 and clocks[-1] == T0 + (N_BODY - 1) * BODY_PERIOD
    # a node on sim time follows the bag: its clock reads bag time while the bag plays
    sim = np.array([s for _, _, s in bodies])
    assert np.all(np.diff(sim) >= 0) and sim[0] >= T0 and sim[-1] <= T0 + (N_BODY - 1) * BODY_PERIOD
    assert sim[-1] >= T0 + (N_BODY - 3) * BODY_PERIOD


def test_rate_offset_and_topic_filter(tmp_path):
    sent = write_bag(tmp_path / "bag", StoragePlugin.MCAP)
    clouds, bodies, clocks, code, log = play(tmp_path / "bag", "-p", "rate:=2.0", "-p", "start_offset:=0.5",
                                             "-p", f"topics:=['{BODY}']")
    assert code == 0, log
    assert not clouds                                             # filtered out
    first = next(k for k in range(N_BODY) if k * BODY_PERIOD >= 500_000_000)
    assert [m.frame_index for _, m, _ in bodies] == [m.frame_index for m in sent[first:]], log
    span = bodies[-1][0] - bodies[3][0]
    assert span == pytest.approx((N_BODY - 4 - first) * BODY_PERIOD * 1e-9 / 2.0, rel=0.3)
    assert min(clocks) >= T0 + 500_000_000


def test_loop_plays_the_bag_again(tmp_path):
    write_bag(tmp_path / "bag", StoragePlugin.MCAP)
    clouds, bodies, clocks, code, log = play(tmp_path / "bag", "-p", "loop:=true", "-p", "rate:=4.0",
                                             "-p", f"topics:=['{BODY}']", timeout=8.0)
    assert code == 0 and "looping" in log, log
    indices = [m.frame_index for _, m, _ in bodies]
    assert len(indices) > N_BODY and indices[N_BODY] == indices[0]
    assert any(b < a for a, b in zip(clocks, clocks[1:]))         # the clock jumped back


def test_missing_bag_and_bag_error_name_the_path(tmp_path):
    proc = ros_processes.start([sys.executable, "-m", "demos_ros.ros.bag_player", "--ros-args",
                                "-p", f"bag:={tmp_path / 'nothing'}"])
    assert proc.proc.wait(timeout=60) == 2, proc.log()
    assert f"'{tmp_path / 'nothing'}': no such bag" in proc.log() and "Traceback" not in proc.log()
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="empty'"):
        open_bag(tmp_path / "empty")


def test_topic_filter_and_unknown_types(tmp_path):
    write_bag(tmp_path / "bag", StoragePlugin.MCAP)
    warnings = []
    reader = open_bag(tmp_path / "bag")
    try:
        assert [t.name for t in bag_topics(reader, (BODY, "/not/recorded"), warnings.append)] == [BODY]
        assert "'/not/recorded'" in warnings[-1]
        with pytest.raises(BagError, match="nothing to play"):
            bag_topics(reader, ("/not/recorded",), warnings.append)
    finally:
        reader.close()
    assert message_class("sensor_msgs/msg/PointCloud2") is PointCloud2
    assert message_class("demos_ros/msg/BodyFrame") is BodyFrame
    assert message_class("no_such_msgs/msg/Thing") is None and message_class("garbage") is None
