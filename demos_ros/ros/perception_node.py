"""ROS 2 node showing the DEMOS perception maps (SAP and BEP) in RViz.

Subscribes (relative names, remap them):
  ``cloud``      sensor_msgs/PointCloud2   scene cloud (sensor-data QoS: best effort)
  ``body_pose``  geometry_msgs/PoseStamped body root position + heading (reliable)

Publishes every tick at ``rate_hz`` (reliable QoS), in the cloud's frame:
  ``perception/bev_elevation``  nav_msgs/OccupancyGrid  BEP elevation map
  ``perception/bev_points``     sensor_msgs/PointCloud2 BEP bin centres at their surface height
  ``perception/sap_points``     sensor_msgs/PointCloud2 SAP bin directions at their angular depth

Each cloud is ingested once (``SceneCloud``: down-sampling and index); each
tick only queries it with the latest pose (``perceive``).  The heading (yaw)
is that of the pose orientation's x axis about world z.

Encodings (all documented for RViz users):

* OccupancyGrid: M x M cells of S / M metres, origin = the heading-aligned
  square's corner (-S/2, -S/2) in the body frame, orientation = yaw (identity
  when ``heading_aligned_bev`` is false), drawn at the camera plane height
  z_root + bev_camera_offset.  Grid x = forward (BEP index a), grid y = left
  (index b).  Cell value v = round(100 (B - elevation_min) /
  (elevation_max - elevation_min)) clipped to 0..100, i.e.
  B = elevation_min + v (elevation_max - elevation_min) / 100; -1 = empty bin.
  With the defaults (-1.2, 0.8) one unit is 2 cm and C0 = 0.8 m maps to 100.
* bev_points: one point per non-empty BEP bin at (bin centre x, y, surface
  height z = z_root + bev_camera_offset - D, D = C0 - B), coloured by B
  over [elevation_min, elevation_max] (blue low .. red high).
* sap_points: one point per non-empty SAP bin at root + depth * (unit vector
  through the bin centre), coloured by depth over [0, sap_depth_max]
  (blue near .. red far).

Bad inputs never stop the node: a malformed cloud is dropped (the previous
scene is kept), a non-finite pose is ignored (the previous pose is kept), and
until a cloud and a pose arrive it logs what is missing; all such logs are
throttled.
"""
from __future__ import annotations

import array
import math
from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core.perception.bev import bin_centres
from demos_ros.core.perception.cloud import CloudError, SceneCloud
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import Perception, PoseError, perceive
from demos_ros.core.perception.spherical import bin_centre_directions
from demos_ros.ros import qos
from demos_ros.ros.pointcloud2 import PointCloudFormatError, create_cloud, read_points
from demos_ros.ros.spinning import run

#: Seconds between two repetitions of the same warning.
LOG_THROTTLE_S = 5.0


# ---------------------------------------------------------------- pure map encodings


def elevation_to_occupancy(bep: np.ndarray, mask: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """BEP (M, M) [forward a, left b] -> OccupancyGrid data (M*M,) int8, row-major.

    Row = grid y = b, column = grid x = a: the grid is ``bep.T``.  Values are
    0..100 over [lo, hi] metres of elevation, -1 for empty bins.
    """
    M, _ = bep.shape
    v = np.rint((bep.astype(np.float64) - lo) * (100.0 / (hi - lo)))  # (M, M)
    np.clip(v, 0, 100, out=v)
    v[~mask] = -1
    return v.T.reshape(M * M).astype(np.int8)  # (M*M,) row b, column a


def grid_origin(root: np.ndarray, yaw: float, cfg: PerceptionConfig) -> tuple[np.ndarray, float]:
    """World position (3,) of the grid's cell-(0, 0) corner and the grid's heading."""
    psi = yaw if cfg.heading_aligned_bev else 0.0
    c, s = math.cos(psi), math.sin(psi)
    h = -cfg.S / 2.0
    corner = np.array([root[0] + c * h - s * h, root[1] + s * h + c * h,
                       root[2] + cfg.bev_camera_offset])
    return corner, psi


def bev_points(p: Perception, root: np.ndarray, yaw: float, cfg: PerceptionConfig):
    """Non-empty BEP bins as points: (n, 3) float64 positions and (n,) elevations B."""
    xy = bin_centres(root, yaw, cfg.S, cfg.M, cfg.heading_aligned_bev)  # (M, M, 2)
    z = root[2] + cfg.bev_camera_offset - (cfg.C0 - p.bep.astype(np.float64))  # (M, M) surface height
    xyz = np.concatenate([xy, z[..., None]], axis=-1)  # (M, M, 3)
    return xyz[p.bep_mask], p.bep[p.bep_mask]


def sap_points(p: Perception, root: np.ndarray, yaw: float, cfg: PerceptionConfig):
    """Non-empty SAP bins as points: (n, 3) float64 positions and (n,) depths."""
    dirs = bin_centre_directions(yaw, cfg.L1, cfg.L2)  # (L1, L2, 3) unit vectors
    xyz = root + p.sap.astype(np.float64)[..., None] * dirs  # (L1, L2, 3)
    return xyz[p.sap_mask], p.sap[p.sap_mask]


def colour_ramp(value: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(n,) values -> (n, 3) uint8 colours, blue at ``lo`` through green to red at ``hi``."""
    t = np.clip((np.asarray(value, np.float64) - lo) / (hi - lo), 0.0, 1.0)[:, None]  # (n, 1)
    centres = np.array([0.75, 0.5, 0.25])  # r, g, b peaks of a jet-like ramp
    rgb = np.clip(1.5 - 4.0 * np.abs(t - centres), 0.0, 1.0)  # (n, 3)
    return np.rint(rgb * 255).astype(np.uint8)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad) of the body x axis about world z for an orientation quaternion.

    atan2(R[1, 0], R[0, 0]) of the rotation matrix of q (q need not be unit):
    the angle of the x axis' projection on the floor, from world +x towards +y.
    """
    n2 = w * w + x * x + y * y + z * z
    return math.atan2(2.0 * (x * y + w * z), n2 - 2.0 * (y * y + z * z))


# ---------------------------------------------------------------- node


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
        self._yaw = 0.0
        self._pose_frame = ""
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._cloud_sub = self.create_subscription(PointCloud2, "cloud", self._on_cloud, qos.sensor_data())
        self._pose_sub = self.create_subscription(PoseStamped, "body_pose", self._on_pose, qos.reliable())
        self._grid_pub = self.create_publisher(OccupancyGrid, "perception/bev_elevation", qos.reliable())
        self._bev_pub = self.create_publisher(PointCloud2, "perception/bev_points", qos.reliable())
        self._sap_pub = self.create_publisher(PointCloud2, "perception/sap_points", qos.reliable())
        self._timer = self.create_timer(1.0 / self._rate_hz, self._on_tick)
        self.get_logger().info(
            f"perception on '{self._cloud_sub.topic_name}' + '{self._pose_sub.topic_name}' at "
            f"{self._rate_hz:g} Hz (K1={self._cfg.K1}, K2={self._cfg.K2}, S={self._cfg.S} m, "
            f"M={self._cfg.M}, voxel={self._cfg.voxel_size} m)")

    def _declare_parameters(self) -> None:
        def number(description: str, lo: float, hi: float) -> ParameterDescriptor:
            return ParameterDescriptor(description=description, floating_point_range=[
                FloatingPointRange(from_value=lo, to_value=hi, step=0.0)])

        self.declare_parameter("rate_hz", 30.0, number("map publishing rate (Hz)", 0.1, 200.0))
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
        try:
            pts = read_points(msg)
            scene = SceneCloud(pts.x, pts.y, pts.z, self._cfg)
        except (PointCloudFormatError, CloudError) as exc:
            self.get_logger().warning(
                f"dropped a malformed cloud on '{self._cloud_sub.topic_name}': {exc}; "
                "keeping the previous scene. Fix the publisher's PointCloud2 layout.",
                throttle_duration_sec=LOG_THROTTLE_S)
            return
        if len(scene) == 0:
            self.get_logger().warning(
                f"cloud on '{self._cloud_sub.topic_name}' has no finite points; the maps will be empty",
                throttle_duration_sec=LOG_THROTTLE_S)
        self._scene, self._cloud_frame = scene, msg.header.frame_id

    def _on_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        root = np.array([p.x, p.y, p.z], dtype=np.float64)
        quat = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
        if not (np.isfinite(root).all() and np.isfinite(quat).all() and np.linalg.norm(quat) > 1e-9):
            self.get_logger().warning(
                f"ignored a body pose on '{self._pose_sub.topic_name}' with a non-finite position or "
                "a non-finite/zero quaternion; keeping the previous pose",
                throttle_duration_sec=LOG_THROTTLE_S)
            return
        self._root, self._yaw = root, yaw_from_quaternion(*quat)
        self._pose_frame = msg.header.frame_id

    def _on_tick(self) -> None:
        if self._scene is None or self._root is None:
            missing = [f"a PointCloud2 on '{self._cloud_sub.topic_name}'" if self._scene is None else None,
                       f"a PoseStamped on '{self._pose_sub.topic_name}'" if self._root is None else None]
            self.get_logger().info(
                f"waiting for {' and '.join(m for m in missing if m)}: publish there or remap "
                "'cloud:=...' / 'body_pose:=...'", throttle_duration_sec=LOG_THROTTLE_S)
            return
        if self._pose_frame and self._pose_frame != self._cloud_frame:
            self.get_logger().warning(
                f"body pose frame '{self._pose_frame}' differs from cloud frame '{self._cloud_frame}'; "
                "no TF lookup is done, publish both in the same frame",
                throttle_duration_sec=LOG_THROTTLE_S)
        try:
            p = perceive(self._scene, self._root, self._yaw, self._cfg)
        except PoseError as exc:
            self.get_logger().error(f"perception failed: {exc}", throttle_duration_sec=LOG_THROTTLE_S)
            return
        header = Header(frame_id=self._cloud_frame, stamp=self.get_clock().now().to_msg())
        self._grid_pub.publish(self._grid_message(header, p))
        xyz, elevation = bev_points(p, self._root, self._yaw, self._cfg)
        self._bev_pub.publish(create_cloud(header, xyz, colour_ramp(elevation, self._elev_lo, self._elev_hi)))
        xyz, depth = sap_points(p, self._root, self._yaw, self._cfg)
        self._sap_pub.publish(create_cloud(header, xyz, colour_ramp(depth, 0.0, self._depth_hi)))

    def _grid_message(self, header: Header, p: Perception) -> OccupancyGrid:
        grid = OccupancyGrid(header=header)
        grid.info.map_load_time = header.stamp
        grid.info.resolution = float(self._cfg.cell)
        grid.info.width = grid.info.height = self._cfg.M
        corner, psi = grid_origin(self._root, self._yaw, self._cfg)
        o = grid.info.origin
        o.position.x, o.position.y, o.position.z = (float(v) for v in corner)
        o.orientation.z, o.orientation.w = math.sin(psi / 2.0), math.cos(psi / 2.0)
        cells = elevation_to_occupancy(p.bep, p.bep_mask, self._elev_lo, self._elev_hi)
        grid.data = array.array("b", cells.tobytes())
        return grid


def main(args=None) -> None:
    run(PerceptionNode, args)


if __name__ == "__main__":
    main()
