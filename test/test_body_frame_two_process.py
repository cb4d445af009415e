"""A BodyFrame published by one process is received intact by another over DDS (loopback)."""
import os
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from demos_ros.msg import BodyFrame
from demos_ros.ros.body_msgs import msgs_to_frames
import ros_processes
from test_body_messages import assert_frames_equal, random_frames

HERE = Path(__file__).resolve().parent
SEED, T = 11, 30  # as in ros_peers/body_frame_talker.py


def test_body_frames_cross_processes_over_dds():
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    talker = ros_processes.start([sys.executable, str(HERE / "ros_peers" / "body_frame_talker.py")])
    received: dict[int, BodyFrame] = {}
    try:
        with rclpy.init():
            node = Node("body_frame_listener")
            qos = QoSProfile(depth=T, reliability=ReliabilityPolicy.RELIABLE)
            node.create_subscription(BodyFrame, "body_frames", lambda m: received.setdefault(m.frame_index, m), qos)
            deadline = time.monotonic() + 30.0
            while len(received) < T and time.monotonic() < deadline and talker.poll() is None:
                rclpy.spin_once(node, timeout_sec=0.1)
            node.destroy_node()
    finally:
        code = talker.stop()
    assert len(received) == T, f"received {len(received)}/{T} frames; talker output:\n{talker.log()}"
    assert code == 0, talker.log()
    expected = random_frames(T, seed=SEED)
    msgs = [received[i] for i in sorted(received)]
    assert all(m.body_id == "talker" and m.header.frame_id == "map" for m in msgs)
    assert_frames_equal(expected, msgs_to_frames(msgs))
    # stamps: 42 s + i/30 s
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
    np.testing.assert_allclose(stamps - 42.0, np.arange(T) / 30.0, atol=1e-9)
