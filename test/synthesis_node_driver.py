"""Driving a synthesis_node process from a test: start it, feed clouds and goals, collect its outputs.

The node runs in its own process (as `ros2 run` starts it) in a namespace of its own; the
test process publishes clouds and goals and subscribes to every output like RViz would.
:func:`in_process_node` builds one in the test's process instead, for tests that call its
tick directly.
"""
from __future__ import annotations

import math
import os
import random
import sys
import time
from contextlib import contextmanager
from typing import Callable, Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.synthesiser import Synthesiser
from demos_ros.msg import BodyFrame, Motion
from demos_ros.ros import qos
from demos_ros.ros.body_markers import BodySurface
from demos_ros.ros.frames import FrameMap
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.synthesis_node import SynthesisNode
from demos_ros.ros.synthesis_settings import SynthesisSettings

import ros_processes
from nets_samples import tiny_networks

STARTUP_S = 60.0   # generous: the machine is shared and torch, the networks and the body model load first


@contextmanager
def in_process_node(settings: SynthesisSettings):
    """A SynthesisNode in this process (frame ``map``, tiny untrained networks, a small body
    surface) inside ``rclpy.init()``; nothing spins it: the test calls its ``_on_tick``."""
    bm = BodyModel.from_config()
    synth = Synthesiser(tiny_networks(), bm, SynthesisConfig())
    surface = BodySurface.build(bm, synth.joints_of, 50, 200)
    with rclpy.init():
        node = SynthesisNode(synth, bm, surface, FrameMap("map", {}), settings)
        try:
            yield node
        finally:
            node.destroy_node()


def namespace(tag: str) -> str:
    return f"/{tag}_{os.getpid()}_{random.randrange(1 << 30)}"


def start_node(ns: str, *ros_args: str) -> ros_processes.NodeProcess:
    return ros_processes.start([sys.executable, "-m", "demos_ros.ros.synthesis_node", "--ros-args",
                                "-r", f"__ns:={ns}", *ros_args])


def pose(frame: str, x: float, y: float, yaw: float = 0.0, z: float = 0.0) -> PoseStamped:
    msg = PoseStamped(header=Header(frame_id=frame))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def diag_values(arr: DiagnosticArray, suffix: str) -> Optional[dict]:
    """The key/values of the status whose name ends with ``suffix`` (and its message under '_message')."""
    for st in arr.status:
        if st.name.endswith(suffix):
            out = {kv.key: kv.value for kv in st.values}
            out["_message"], out["_level"] = st.message, int.from_bytes(st.level, "little") \
                if isinstance(st.level, bytes) else int(st.level)
            return out
    return None


class Observer:
    """A test-side node in ``ns``: publishes clouds and goals, records every output of the node."""

    def __init__(self, ns: str, bodies: tuple[str, ...] = ("",)) -> None:
        self.node = Node(f"synthesis_observer_{random.randrange(1 << 30)}", namespace=ns)
        n = self.node
        self.bodies: list[BodyFrame] = []
        self.body_times: list[float] = []       # monotonic receive time of each BodyFrame
        self.diags: list[DiagnosticArray] = []
        self.markers: list[MarkerArray] = []
        self.paths: list[Path] = []
        self.points: list[PointCloud2] = []
        self.motions: list[Motion] = []

        def on_body(m):
            self.bodies.append(m)
            self.body_times.append(time.monotonic())
        n.create_subscription(BodyFrame, "body", on_body, qos.reliable(depth=200))
        n.create_subscription(DiagnosticArray, "diagnostics", self.diags.append, qos.reliable(depth=20))
        n.create_subscription(MarkerArray, "markers", self.markers.append, qos.reliable(depth=50))
        n.create_subscription(Path, "path", self.paths.append, qos.reliable(depth=50))
        n.create_subscription(PointCloud2, "body_points", self.points.append, qos.reliable(depth=20))
        n.create_subscription(Motion, "motion", self.motions.append, qos.reliable(depth=20))
        self.cloud_pub = n.create_publisher(PointCloud2, "cloud", qos.reliable(depth=2))
        self.goal_pubs = {b: n.create_publisher(PoseStamped, f"{b}/goal_pose" if b else "goal_pose", qos.reliable())
                          for b in bodies}
        self.initial_pubs = {b: n.create_publisher(PoseWithCovarianceStamped,
                                                   f"{b}/initialpose" if b else "initialpose", qos.reliable())
                             for b in bodies}
        self.reset_client = n.create_client(Trigger, "reset")

    def publish_cloud(self, points: np.ndarray, frame: str = "map") -> None:
        self.cloud_pub.publish(create_cloud(Header(frame_id=frame, stamp=self.node.get_clock().now().to_msg()),
                                            points))

    def spin_for(self, seconds: float, every: Optional[Callable[[], None]] = None, period: float = 0.1) -> None:
        """Spin ``seconds``, calling ``every()`` each ``period`` s (a cloud publisher at 1 / period Hz)."""
        end = time.monotonic() + seconds
        next_call = time.monotonic()
        while time.monotonic() < end:
            if every is not None and time.monotonic() >= next_call:
                every()
                next_call += period
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def spin_until(self, done: Callable[[], bool], timeout: float, proc=None,
                   every: Optional[Callable[[], None]] = None, period: float = 0.1) -> bool:
        end = time.monotonic() + timeout
        next_call = time.monotonic()
        while time.monotonic() < end:
            if done():
                return True
            if proc is not None and proc.poll() is not None:
                return False
            if every is not None and time.monotonic() >= next_call:
                every()
                next_call += period
            rclpy.spin_once(self.node, timeout_sec=0.01)
        return done()

    def last_diag(self, suffix: str) -> Optional[dict]:
        for arr in reversed(self.diags):
            v = diag_values(arr, suffix)
            if v is not None:
                return v
        return None

    def reset(self, timeout: float = 10.0):
        if not self.reset_client.wait_for_service(timeout_sec=timeout):
            return None
        fut = self.reset_client.call_async(Trigger.Request())
        rclpy.spin_until_future_complete(self.node, fut, timeout_sec=timeout)
        return fut.result()

    def bodies_received_in(self, seconds: float, body_id: Optional[str] = None) -> int:
        """BodyFrames (of ``body_id``) received in the last ``seconds``."""
        now = time.monotonic()
        return sum(1 for m, t in zip(self.bodies, self.body_times)
                   if now - t <= seconds and (body_id is None or m.body_id == body_id))

    def close(self) -> None:
        self.node.destroy_node()
