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

The scenario is built before the node: ``main()`` reads the parameters
(:func:`read_settings`) and the world config, builds the stream
(:func:`build_stream`) and hands it to :class:`ScenarioNode`.  An unknown
preset, a seed it cannot be built for or a bad parameter value is a fatal log
line and exit status 2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import FPS
from demos_ros.core.perception.cloud import voxel_downsample
from demos_ros.core.polyline import arc_lengths, locate
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pedestrian import Pedestrians
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.dynamic import DynamicScene, PersonFactory
from demos_ros.core.world.scan import scan_points
from demos_ros.core.world.scenarios import SCENARIOS, Scenario, ScenarioError, build_scenario
from demos_ros.ros import qos
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.spinning import fatal_on, run

NODE_NAME = "scenario_node"


class ScenarioBuildError(Exception):
    """The scenario the parameters ask for cannot be built (unknown preset, no path for this seed)."""


@dataclass(frozen=True)
class ScenarioSettings:
    """The node's parameters (described in :func:`declare_parameters`)."""
    scenario: str = "person_crossing"
    seed: int = 0
    rate_hz: float = FPS
    frame_id: str = "map"
    start_time: float = 0.0
    cloud_voxel: float = 0.05
    loop: bool = True
    pelvis_height: float = 0.95


@dataclass(frozen=True)
class ScenarioStream:
    """A built scenario, ready to stream: the preset and its per-frame cloud source."""
    scenario: Scenario
    dynamic: DynamicScene      # static scan (thinned) + moving obstacles, cloud_at(t) -> (N, 3)
    static_points: int         # points of the static scan in every cloud


def build_stream(settings: ScenarioSettings, cfg: WorldConfig, people: PersonFactory) -> ScenarioStream:
    """Build ``settings.scenario`` and scan its scene once (thinned to ``cloud_voxel``).

    ``people`` makes the walking bodies of the preset's people.  Raises
    ScenarioBuildError for an unknown preset or a seed it cannot be built for.
    """
    try:
        scenario = build_scenario(settings.scenario, settings.seed, cfg, people)
    except (ValueError, ScenarioError) as exc:
        raise ScenarioBuildError(str(exc)) from exc
    static = scan_points(scenario.scene, cfg.scan, settings.seed)  # (N, 3)
    static = voxel_downsample(static, settings.cloud_voxel)  # thin once; moving obstacles keep their own density
    return ScenarioStream(scenario, scenario.dynamic(static, rate=settings.rate_hz), len(static))


def declare_parameters(node: Node, settings: ScenarioSettings, *, ignore_override: bool = False) -> ScenarioSettings:
    """Declare the scenario node's parameters on ``node``; the settings they hold.

    ``settings`` gives the defaults; the node's overrides (``--ros-args -p``,
    parameter files) win unless ``ignore_override``.  A value of the wrong type
    or out of range raises rclpy's ParameterException.
    """
    def rng(lo: float, hi: float) -> list[FloatingPointRange]:
        return [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]

    descriptors = {
        "scenario": ParameterDescriptor(
            description=f"scenario preset, one of {sorted(SCENARIOS)}", read_only=True),
        "seed": ParameterDescriptor(description="seed of the procedural scene and obstacles", read_only=True),
        "rate_hz": ParameterDescriptor(
            description="publishing rate (Hz); frame k is scenario time k / rate_hz", read_only=True,
            floating_point_range=rng(1.0, 120.0)),
        "frame_id": ParameterDescriptor(
            description="frame of every published message (the scene's world frame)", read_only=True),
        "start_time": ParameterDescriptor(
            description="scenario time (s) of the first published frame (skip ahead)", read_only=True,
            floating_point_range=rng(0.0, 3600.0)),
        "cloud_voxel": ParameterDescriptor(
            description="voxel (m) the static scan is thinned to once before streaming; 0 = full scan",
            read_only=True, floating_point_range=rng(0.0, 1.0)),
        "loop": ParameterDescriptor(description="restart the scenario after its duration (false: hold the last frame)"),
        "pelvis_height": ParameterDescriptor(
            description="height (m) of the reference body's pelvis above the floor", floating_point_range=rng(0.0, 3.0)),
    }
    values = {}
    for f in fields(ScenarioSettings):
        param = node.declare_parameter(f.name, getattr(settings, f.name), descriptors[f.name],
                                       ignore_override=ignore_override)
        values[f.name] = param.value
    return ScenarioSettings(**values)


def path_pose_at(points: np.ndarray, yaw: np.ndarray, z: np.ndarray, distance: float) -> tuple[np.ndarray, float]:
    """Position (3,) and heading at arc length ``distance`` along a path.

    ``points`` (P, 2), ``yaw`` (P,) and floor height ``z`` (P,) as in
    ``PlannedPath``; the distance is clamped to [0, length], so the body waits
    at the start and stops at the end.  Heading is interpolated the short way
    round.
    """
    (i,), (f,) = locate(arc_lengths(points), [distance])
    xy = points[i] + f * (points[i + 1] - points[i])                     # (2,)
    height = z[i] + f * (z[i + 1] - z[i])
    dyaw = math.atan2(math.sin(yaw[i + 1] - yaw[i]), math.cos(yaw[i + 1] - yaw[i]))
    return np.array([xy[0], xy[1], height]), float(yaw[i] + f * dyaw)


def pose_message(header: Header, x: float, y: float, z: float, yaw: float) -> PoseStamped:
    msg = PoseStamped(header=header)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    return msg


class ScenarioNode(Node):
    """Publishes a built scenario's cloud stream, reference body pose and goal.

    ``stream`` comes from :func:`build_stream` with the same ``settings``;
    the node declares ``settings`` as its parameters as they are (``loop``
    and ``pelvis_height`` can be changed while it runs).  Constructing it does
    no work beyond creating publishers and the timer.
    """

    def __init__(self, stream: ScenarioStream, settings: ScenarioSettings = ScenarioSettings(), **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        declare_parameters(self, settings, ignore_override=True)  # what the stream was built with
        self._scenario = stream.scenario
        self._dynamic = stream.dynamic
        self._rate_hz = settings.rate_hz
        self._frame_id = settings.frame_id
        self._start_time = settings.start_time
        self._loop = settings.loop
        self._pelvis_height = settings.pelvis_height
        self._frame = 0
        self._goal = None
        self._cloud_pub = self.create_publisher(PointCloud2, "cloud", qos.reliable(depth=2))
        self._pose_pub = self.create_publisher(PoseStamped, "body_pose", qos.reliable())
        self._goal_pub = self.create_publisher(PoseStamped, "goal_pose", qos.latched())
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._timer = self.create_timer(1.0 / self._rate_hz, self._on_tick)
        self.get_logger().info(
            f"scenario '{settings.scenario}' (seed {settings.seed}): {stream.static_points} static scan points, "
            f"{len(self._scenario.obstacles)} moving obstacles, {self._scenario.duration:.1f} s, "
            f"publishing '{self._cloud_pub.topic_name}', '{self._pose_pub.topic_name}', "
            f"'{self._goal_pub.topic_name}' at {self._rate_hz:g} Hz in frame '{self._frame_id}'")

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
            xyz, yaw = path_pose_at(path.points, path.yaw, path.z, self._scenario.body_speed * t)
            self._pose_pub.publish(pose_message(header, xyz[0], xyz[1], xyz[2] + self._pelvis_height, yaw))
        goal = self._scenario.goal_at(t)
        if goal != self._goal:
            self._goal = goal
            self._goal_pub.publish(pose_message(header, goal[0], goal[1], 0.0, goal[2]))
            self.get_logger().info(f"goal at t={t:.2f} s: x={goal[0]:.2f} y={goal[1]:.2f} yaw={goal[2]:.2f}")
        self._frame += 1


def read_settings() -> ScenarioSettings:
    """The node's parameters as given on the command line / in parameter files.

    A short-lived node of the same name (so remappings and per-node parameter
    files apply) declares and reads them, and is destroyed again before the
    scenario is built.
    """
    reader = Node(NODE_NAME, start_parameter_services=False, enable_rosout=False)
    try:
        return declare_parameters(reader, ScenarioSettings())
    finally:
        reader.destroy_node()


def make_node() -> ScenarioNode:
    """Read the parameters and the configs, build the scenario, then the node."""
    settings = read_settings()
    cfg = WorldConfig.from_config()
    people = Pedestrians(BodyModel.from_config(), MotionConfig.from_config(), cfg.dynamic.density)
    return ScenarioNode(build_stream(settings, cfg, people), settings)


#: Exit status 2 with a fatal log line for a bad parameter or a scenario that cannot be built.
report_error = fatal_on(NODE_NAME, [
    (ScenarioBuildError, "cannot build the scenario: {exc}. Pick another 'scenario' or 'seed' parameter."),
    (ParameterException, "bad parameter: {exc}")])

def main(args=None) -> None:
    run(make_node, args, on_error=report_error)


if __name__ == "__main__":
    main()
