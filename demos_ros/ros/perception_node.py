"""ROS 2 node showing the DEMOS perception maps (SAP and BEP) in RViz.

Subscribes (relative names, remap them), both best effort (``qos.sensor_data``),
which matches any publisher, reliable or best effort:
  ``cloud``      sensor_msgs/PointCloud2   scene cloud
  ``body_pose``  geometry_msgs/PoseStamped body root position + orientation

Publishes every tick at ``rate_hz`` (reliable QoS), in the cloud's frame:
  ``perception/bev_elevation``  nav_msgs/OccupancyGrid  BEP elevation map
  ``perception/bev_points``     sensor_msgs/PointCloud2 BEP bin centres at their surface height
  ``perception/sap_points``     sensor_msgs/PointCloud2 SAP bin directions at their angular depth

Each cloud is ingested once (``SceneCloud``: down-sampling and index); each
tick only queries it with the latest pose (``perceive``).  The heading is
``rotations.body_heading`` of the pose orientation (the yaw of the body x
axis while upright, defined for lying bodies too).  The message encodings
are documented in ``demos_ros/ros/map_msgs.py``.

Bad inputs never stop the node: a cloud the reader or the core rejects is
dropped (the previous scene is kept), a pose with a non-finite position or a
quaternion that cannot be normalised is ignored (the previous pose is kept),
a tick whose perception or encoding fails publishes nothing, a publisher
whose QoS cannot match an input is named, and until a cloud and a pose
arrive the node logs what is missing.  Logs are throttled per cause, so
every kind of bad input is reported.
"""
from __future__ import annotations

from typing import Hashable, Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core.constants import FPS
from demos_ros.core.perception.cloud import CloudError, SceneCloud
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import perceive
from demos_ros.ros import qos
from demos_ros.ros.log_throttle import CauseThrottle
from demos_ros.ros.map_msgs import PoseMessageError, bev_cloud, body_pose_arrays, occupancy_grid, sap_cloud
from demos_ros.ros.pointcloud2 import PointCloudFormatError, read_points
from demos_ros.ros.spinning import run

#: Seconds between two log lines of the same cause.
LOG_THROTTLE_S = 5.0


class PerceptionNode(Node):
    """Ingests scene clouds, tracks the body pose, publishes SAP/BEP maps on a timer."""

    def __init__(self) -> None:
        super().__init__("perception_node")
        self._declare_parameters()
        path = self.get_parameter("perception_config").value
        self._cfg = PerceptionConfig.from_config(paths=[path] if path else None)
        self._scene: Optional[SceneCloud] = None
        self._cloud_frame = ""
        self._root: Optional[np.ndarray] = None  # (3,) world position
        self._heading = 0.0  # rad, rotations.body_heading of the pose orientation
        self._pose_frame = ""
        self._throttle = CauseThrottle(LOG_THROTTLE_S)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._cloud_sub = self._input(PointCloud2, "cloud", self._on_cloud)
        self._pose_sub = self._input(PoseStamped, "body_pose", self._on_pose)
        self._grid_pub = self.create_publisher(OccupancyGrid, "perception/bev_elevation", qos.reliable())
        self._bev_pub = self.create_publisher(PointCloud2, "perception/bev_points", qos.reliable())
        self._sap_pub = self.create_publisher(PointCloud2, "perception/sap_points", qos.reliable())
        self._timer = self.create_timer(1.0 / self._rate_hz, self._on_tick)
        self.get_logger().info(
            f"perception on '{self._cloud_sub.topic_name}' + '{self._pose_sub.topic_name}' at "
            f"{self._rate_hz:g} Hz (K1={self._cfg.K1}, K2={self._cfg.K2}, S={self._cfg.S} m, "
            f"M={self._cfg.M}, voxel={self._cfg.voxel_size} m)")

    def _input(self, msg_type, topic: str, callback):
        """A best-effort input (matches any publisher) that names incompatible publishers."""
        return qos.best_effort_input(self, msg_type, topic, callback, self._log)

    def _log(self, level: str, cause: Hashable, text: str) -> None:
        """Log ``text`` unless a line of the same ``cause`` went out less than LOG_THROTTLE_S ago."""
        self._throttle.log(self.get_logger(), level, cause, text)

    def _declare_parameters(self) -> None:
        def number(description: str, lo: float, hi: float) -> ParameterDescriptor:
            return ParameterDescriptor(description=description, floating_point_range=[
                FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])

        self.declare_parameter("rate_hz", FPS, number("map publishing rate (Hz)", 0.1, 200.0))
        self.declare_parameter("perception_config", "", ParameterDescriptor(
            description="YAML file with a 'perception' section; empty = shipped config/perception.yaml",
            read_only=True))
        self.declare_parameter("elevation_min", -1.2, number(
            "elevation B (m) shown as 0 in the OccupancyGrid and blue in bev_points", -20.0, 20.0))
        self.declare_parameter("elevation_max", 0.8, number(
            "elevation B (m) shown as 100 in the OccupancyGrid and red in bev_points", -20.0, 20.0))
        self.declare_parameter("sap_depth_max", 3.0, number(
            "SAP angular depth (m) coloured red in sap_points (0 m is blue)", 0.01, 100.0))
        self._refresh_cached_parameters()

    def _refresh_cached_parameters(self) -> None:
        self._rate_hz = float(self.get_parameter("rate_hz").value)
        self._elev_lo = float(self.get_parameter("elevation_min").value)
        self._elev_hi = float(self.get_parameter("elevation_max").value)
        self._depth_hi = float(self.get_parameter("sap_depth_max").value)

    def _validate_parameters(self, params) -> SetParametersResult:
        new = {p.name: p.value for p in params}
        lo = float(new.get("elevation_min", self.get_parameter("elevation_min").value))
        hi = float(new.get("elevation_max", self.get_parameter("elevation_max").value))
        if not lo < hi:
            return SetParametersResult(
                successful=False, reason=f"elevation_min ({lo}) must be below elevation_max ({hi})")
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params) -> None:
        self._refresh_cached_parameters()
        if self._timer.timer_period_ns != round(1e9 / self._rate_hz):
            self._timer.timer_period_ns = round(1e9 / self._rate_hz)

    # -- callbacks

    def _on_cloud(self, msg: PointCloud2) -> None:
        topic = self._cloud_sub.topic_name
        try:
            pts = read_points(msg)
            scene = SceneCloud(pts.x, pts.y, pts.z, self._cfg)
        except (PointCloudFormatError, CloudError) as exc:
            self._log("warning", ("cloud", type(exc).__name__, getattr(exc, "field", "")),
                      f"dropped a malformed cloud on '{topic}': {exc}; keeping the previous scene. "
                      "Fix the publisher's PointCloud2 layout.")
            return
        except Exception as exc:  # noqa: BLE001 - any failure on one cloud is that cloud's fault
            self._log("error", ("cloud", type(exc).__name__),
                      f"dropped a cloud on '{topic}' that could not be ingested "
                      f"({type(exc).__name__}: {exc}); keeping the previous scene")
            return
        if len(scene) == 0:
            self._log("warning", ("cloud", "empty"),
                      f"cloud on '{topic}' has no finite points; the maps will be empty")
        self._scene, self._cloud_frame = scene, msg.header.frame_id

    def _on_pose(self, msg: PoseStamped) -> None:
        try:
            root, heading = body_pose_arrays(msg.pose)
        except PoseMessageError as exc:
            self._log("warning", ("pose", exc.part),
                      f"ignored a body pose on '{self._pose_sub.topic_name}': {exc}; keeping the previous pose")
            return
        self._root, self._heading = root, heading
        self._pose_frame = msg.header.frame_id

    def _on_tick(self) -> None:
        if self._scene is None or self._root is None:
            missing = [f"a PointCloud2 on '{self._cloud_sub.topic_name}'" if self._scene is None else None,
                       f"a PoseStamped on '{self._pose_sub.topic_name}'" if self._root is None else None]
            self._log("info", ("waiting",),
                      f"waiting for {' and '.join(m for m in missing if m)}: publish there or remap "
                      "'cloud:=...' / 'body_pose:=...'")
            return
        if self._pose_frame and self._pose_frame != self._cloud_frame:
            self._log("warning", ("frames", self._pose_frame, self._cloud_frame),
                      f"body pose frame '{self._pose_frame}' differs from cloud frame '{self._cloud_frame}'; "
                      "no TF lookup is done, publish both in the same frame")
        header = Header(frame_id=self._cloud_frame, stamp=self.get_clock().now().to_msg())
        root, heading, cfg = self._root, self._heading, self._cfg
        try:
            p = perceive(self._scene, root, heading, cfg)
            grid = occupancy_grid(header, p, root, heading, cfg, self._elev_lo, self._elev_hi)
            bev = bev_cloud(header, p, root, heading, cfg, self._elev_lo, self._elev_hi)
            sap = sap_cloud(header, p, root, heading, cfg, self._depth_hi)
        except Exception as exc:  # noqa: BLE001 - a pose/scene the core or an encoder rejects
            self._log("error", ("tick", type(exc).__name__),
                      f"no maps for this tick: perception of the pose at {root.tolist()} failed "
                      f"({type(exc).__name__}: {exc}); waiting for the next cloud or pose")
            return
        self._grid_pub.publish(grid)
        self._bev_pub.publish(bev)
        self._sap_pub.publish(sap)


def main(args=None) -> None:
    run(PerceptionNode, args)


if __name__ == "__main__":
    main()
