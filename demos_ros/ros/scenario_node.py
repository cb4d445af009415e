"""ROS 2 node that plays a synthetic dynamic scenario as live topics.

It builds one of the world's scenario presets (``demos_ros.core.world.scenarios``:
a procedural scanned scene, moving people or vehicles, a start and a goal),
samples the static scene like a scan once, and then publishes every tick at
``rate_hz`` (frame k is scenario time k / rate_hz, so the stream is the same on
every run; ``start_time`` skips ahead):

  ``cloud``      sensor_msgs/PointCloud2    static scan + moving obstacles at time t
  ``body_pose``  geometry_msgs/PoseStamped  a scripted reference body walking the
                                            scenario's planned path at its speed
                                            (pelvis height ``pelvis_height``)
  ``goal_pose``  geometry_msgs/PoseStamped  the goal on the floor (z = 0) with its heading
                                            (latched; re-sent when it moves)

The reference body is scripted, not synthesised: it lets perception and RViz
set-ups be exercised against a moving body and a changing cloud. All topics
are relative (remap them) and in the frame ``frame_id``. Clouds are published
reliable with a shallow queue so that both reliable (RViz default) and
best-effort (sensor-data) subscribers receive them.
"""
from __future__ import annotations

import math

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core.body.model import BodyModel
from demos_ros.core.perception.cloud import voxel_downsample
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pedestrian import Pedestrians
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.scan import scan_points
from demos_ros.core.world.scenarios import SCENARIOS, ScenarioError, build_scenario
from demos_ros.ros import qos
from demos_ros.ros.spinning import construct, spin
from demos_ros.ros.pointcloud2 import create_cloud


def path_pose_at(points: np.ndarray, yaw: np.ndarray, distance: float) -> tuple[np.ndarray, float]:
    """Position (2,) and heading at arc length ``distance`` along a polyline.

    ``points`` (P, 2) and ``yaw`` (P,) as in ``PlannedPath``; the distance is
    clamped to [0, length], so the body waits at the start and stops at the end.
    """
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)  # (P-1,)
    s = np.concatenate([[0.0], np.cumsum(seg)])  # (P,) arc length at each point
    d = float(np.clip(distance, 0.0, s[-1]))
    i = int(np.clip(np.searchsorted(s, d, side="right") - 1, 0, len(seg) - 1))
    f = 0.0 if seg[i] <= 0 else (d - s[i]) / seg[i]
    xy = points[i] + f * (points[i + 1] - points[i])
    dyaw = math.atan2(math.sin(yaw[i + 1] - yaw[i]), math.cos(yaw[i + 1] - yaw[i]))
    return xy, float(yaw[i] + f * dyaw)


def pose_message(header: Header, x: float, y: float, z: float, yaw: float) -> PoseStamped:
    msg = PoseStamped(header=header)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    return msg


class ScenarioNode(Node):
    """Publishes a scenario's cloud stream, reference body pose and goal."""

    def __init__(self) -> None:
        super().__init__("scenario_node")
        self._declare_parameters()
        name = self.get_parameter("scenario").value
        seed = int(self.get_parameter("seed").value)
        self._rate_hz = float(self.get_parameter("rate_hz").value)
        self._frame_id = self.get_parameter("frame_id").value
        self._loop = bool(self.get_parameter("loop").value)
        self._pelvis_height = float(self.get_parameter("pelvis_height").value)
        self._start_time = float(self.get_parameter("start_time").value)
        cfg = WorldConfig.from_config()
        people = Pedestrians(BodyModel.from_config(), MotionConfig.from_config(), cfg.dynamic.density)
        self._scenario = build_scenario(name, seed, cfg, people)  # ValueError/ScenarioError reach main()
        static = scan_points(self._scenario.scene, cfg.scan, seed)
        voxel = float(self.get_parameter("cloud_voxel").value)
        static = voxel_downsample(static, voxel)  # thin the stream once; moving obstacles keep their own density
        self._dynamic = self._scenario.dynamic(static, rate=self._rate_hz)
        self._frame = 0
        self._goal = None
        self._cloud_pub = self.create_publisher(PointCloud2, "cloud", qos.reliable(depth=2))
        self._pose_pub = self.create_publisher(PoseStamped, "body_pose", qos.reliable())
        self._goal_pub = self.create_publisher(PoseStamped, "goal_pose", qos.latched())
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._timer = self.create_timer(1.0 / self._rate_hz, self._on_tick)
        self.get_logger().info(
            f"scenario '{name}' (seed {seed}): {len(static)} static scan points, "
            f"{len(self._scenario.obstacles)} moving obstacles, {self._scenario.duration:.1f} s, "
            f"publishing '{self._cloud_pub.topic_name}', '{self._pose_pub.topic_name}', "
            f"'{self._goal_pub.topic_name}' at {self._rate_hz:g} Hz in frame '{self._frame_id}'")

    def _declare_parameters(self) -> None:
        self.declare_parameter("scenario", "person_crossing", ParameterDescriptor(
            description=f"scenario preset, one of {sorted(SCENARIOS)}", read_only=True))
        self.declare_parameter("seed", 0, ParameterDescriptor(
            description="seed of the procedural scene and obstacles", read_only=True))
        self.declare_parameter("rate_hz", 30.0, ParameterDescriptor(
            description="publishing rate (Hz); frame k is scenario time k / rate_hz", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=120.0, step=0.0)]))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame of every published message (the scene's world frame)", read_only=True))
        self.declare_parameter("start_time", 0.0, ParameterDescriptor(
            description="scenario time (s) of the first published frame (skip ahead)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)]))
        self.declare_parameter("cloud_voxel", 0.05, ParameterDescriptor(
            description="voxel (m) the static scan is thinned to once before streaming; 0 = full scan",
            read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1.0, step=0.0)]))
        self.declare_parameter("loop", True, ParameterDescriptor(
            description="restart the scenario after its duration (false: hold the last frame)"))
        self.declare_parameter("pelvis_height", 0.95, ParameterDescriptor(
            description="height (m) of the reference body's pelvis above the floor",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3.0, step=0.0)]))

    def _apply_parameters(self, params) -> None:
        for p in params:
            if p.name == "loop":
                self._loop = bool(p.value)
            elif p.name == "pelvis_height":
                self._pelvis_height = float(p.value)

    def _scenario_time(self) -> float:
        t = self._start_time + self._frame / self._rate_hz
        if self._loop and self._scenario.duration > 0:
            return t % self._scenario.duration
        return min(t, self._scenario.duration)

    def _on_tick(self) -> None:
        t = self._scenario_time()
        header = Header(frame_id=self._frame_id, stamp=self.get_clock().now().to_msg())
        self._cloud_pub.publish(create_cloud(header, self._dynamic.cloud_at(t)))
        path = self._scenario.reference_path
        if path is not None:
            xy, yaw = path_pose_at(path.points, path.yaw, self._scenario.body_speed * t)
            z = float(np.interp(self._scenario.body_speed * t, np.linspace(0, path.length, len(path.z)), path.z))
            self._pose_pub.publish(pose_message(header, xy[0], xy[1], z + self._pelvis_height, yaw))
        goal = self._scenario.goal_at(t)
        if goal != self._goal:
            self._goal = goal
            self._goal_pub.publish(pose_message(header, goal[0], goal[1], 0.0, goal[2]))
            self.get_logger().info(f"goal at t={t:.2f} s: x={goal[0]:.2f} y={goal[1]:.2f} yaw={goal[2]:.2f}")
        self._frame += 1


def main(args=None) -> None:
    try:
        with rclpy.init(args=args):
            try:
                node = construct(ScenarioNode)
            except (ValueError, ScenarioError) as exc:
                rclpy.logging.get_logger("scenario_node").fatal(
                    f"cannot build the scenario: {exc}. Pick another 'scenario' or 'seed' parameter.")
                raise SystemExit(2) from exc
            spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
