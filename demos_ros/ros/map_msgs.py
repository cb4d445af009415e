"""Perception maps (SAP, BEP) -> ROS messages, and the body pose they are taken at <- ROS.

Read side: :func:`body_pose_arrays` turns a ``geometry_msgs/Pose`` into the
root position and the body heading perception needs.  Write side: the maps
of one :class:`~demos_ros.core.perception.pblsp.Perception` become an
``nav_msgs/OccupancyGrid`` (:func:`occupancy_grid`) and two coloured
``sensor_msgs/PointCloud2`` (:func:`bev_cloud`, :func:`sap_cloud`).  The
array steps (:func:`elevation_to_occupancy`, :func:`grid_origin`,
:func:`bev_points`, :func:`sap_points`, :func:`colour_ramp`) are pure numpy.

Encodings (documented for RViz users):

* OccupancyGrid: M x M cells of S / M metres, origin = the heading-aligned
  square's corner (-S/2, -S/2) in the body frame, orientation = heading
  (identity when ``heading_aligned_bev`` is false), drawn at the camera plane
  height z_root + bev_camera_offset.  Grid x = forward (BEP index a), grid
  y = left (index b); data row-major, row = grid y, column = grid x.  Cell
  value v = round(100 (B - elevation_min) / (elevation_max - elevation_min))
  clipped to 0..100, i.e. B = elevation_min + v (elevation_max -
  elevation_min) / 100; -1 = empty bin.  With the defaults (-1.2, 0.8) one
  unit is 2 cm and C0 = 0.8 m maps to 100.
* bev_points: one point per non-empty BEP bin at (bin centre x, y, surface
  height z = z_root + bev_camera_offset - D, D = C0 - B), coloured by B over
  [elevation_min, elevation_max] (blue low .. red high).
* sap_points: one point per non-empty SAP bin at root + depth * (unit vector
  through the bin centre), coloured by depth over [0, sap_depth_max]
  (blue near .. red far).

The heading is :func:`demos_ros.core.rotations.body_heading` of the pose's
orientation: the yaw of the body x axis while upright, defined for lying and
reclining bodies too.  ROS quaternions are ``(x, y, z, w)``; the core uses
``(w, x, y, z)``.
"""
from __future__ import annotations

import array
import math

import numpy as np
from geometry_msgs.msg import Pose
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core import rotations
from demos_ros.core.perception.bev import bin_centres
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import Perception
from demos_ros.core.perception.spherical import bin_centre_directions
from demos_ros.ros.body_msgs import PoseMessageError, pose_arrays
from demos_ros.ros.pointcloud2 import create_cloud

__all__ = [
    "PoseMessageError",
    "body_pose_arrays",
    "elevation_to_occupancy",
    "grid_origin",
    "bev_points",
    "sap_points",
    "colour_ramp",
    "occupancy_grid",
    "bev_cloud",
    "sap_cloud",
]


# ---------------------------------------------------------------- reading


def body_pose_arrays(pose: Pose) -> tuple[np.ndarray, float]:
    """(root (3,) float64 world position, body heading (rad)) of a ``geometry_msgs/Pose``.

    The pose is read by :func:`demos_ros.ros.body_msgs.pose_arrays`, which
    raises :class:`PoseMessageError` for a non-finite position or a quaternion
    that cannot be normalised.
    """
    root, R = pose_arrays(pose)  # (3,), (3, 3)
    return root, float(rotations.body_heading(R))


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


def grid_origin(root: np.ndarray, heading: float, cfg: PerceptionConfig) -> tuple[np.ndarray, float]:
    """World position (3,) of the grid's cell-(0, 0) corner and the grid's heading."""
    psi = heading if cfg.heading_aligned_bev else 0.0
    c, s = math.cos(psi), math.sin(psi)
    h = -cfg.S / 2.0
    corner = np.array([root[0] + c * h - s * h, root[1] + s * h + c * h,
                       root[2] + cfg.bev_camera_offset])
    return corner, psi


def bev_points(p: Perception, root: np.ndarray, heading: float, cfg: PerceptionConfig):
    """Non-empty BEP bins as points: (n, 3) float64 positions and (n,) elevations B."""
    xy = bin_centres(root, heading, cfg.S, cfg.M, cfg.heading_aligned_bev)  # (M, M, 2)
    z = root[2] + cfg.bev_camera_offset - (cfg.C0 - p.bep.astype(np.float64))  # (M, M) surface height
    xyz = np.concatenate([xy, z[..., None]], axis=-1)  # (M, M, 3)
    return xyz[p.bep_mask], p.bep[p.bep_mask]


def sap_points(p: Perception, root: np.ndarray, heading: float, cfg: PerceptionConfig):
    """Non-empty SAP bins as points: (n, 3) float64 positions and (n,) depths."""
    dirs = bin_centre_directions(heading, cfg.L1, cfg.L2)  # (L1, L2, 3) unit vectors
    xyz = root + p.sap.astype(np.float64)[..., None] * dirs  # (L1, L2, 3)
    return xyz[p.sap_mask], p.sap[p.sap_mask]


def colour_ramp(value: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(n,) values -> (n, 3) uint8 colours, blue at ``lo`` through green to red at ``hi``."""
    t = np.clip((np.asarray(value, np.float64) - lo) / (hi - lo), 0.0, 1.0)[:, None]  # (n, 1)
    centres = np.array([0.75, 0.5, 0.25])  # r, g, b peaks of a jet-like ramp
    rgb = np.clip(1.5 - 4.0 * np.abs(t - centres), 0.0, 1.0)  # (n, 3)
    return np.rint(rgb * 255).astype(np.uint8)


# ---------------------------------------------------------------- messages


def occupancy_grid(header: Header, p: Perception, root: np.ndarray, heading: float,
                   cfg: PerceptionConfig, lo: float, hi: float) -> OccupancyGrid:
    """The BEP map as an OccupancyGrid, elevation [lo, hi] m mapped onto 0..100."""
    grid = OccupancyGrid(header=header)
    grid.info.map_load_time = header.stamp
    grid.info.resolution = float(cfg.cell)
    grid.info.width = grid.info.height = cfg.M
    corner, psi = grid_origin(root, heading, cfg)
    o = grid.info.origin
    o.position.x, o.position.y, o.position.z = (float(v) for v in corner)
    o.orientation.z, o.orientation.w = math.sin(psi / 2.0), math.cos(psi / 2.0)
    grid.data = array.array("b", elevation_to_occupancy(p.bep, p.bep_mask, lo, hi).tobytes())
    return grid


def bev_cloud(header: Header, p: Perception, root: np.ndarray, heading: float,
              cfg: PerceptionConfig, lo: float, hi: float) -> PointCloud2:
    """Non-empty BEP bins at their surface height, coloured by elevation over [lo, hi] m."""
    xyz, elevation = bev_points(p, root, heading, cfg)
    return create_cloud(header, xyz, colour_ramp(elevation, lo, hi))


def sap_cloud(header: Header, p: Perception, root: np.ndarray, heading: float,
              cfg: PerceptionConfig, depth_max: float) -> PointCloud2:
    """Non-empty SAP bins at their angular depth, coloured by depth over [0, depth_max] m."""
    xyz, depth = sap_points(p, root, heading, cfg)
    return create_cloud(header, xyz, colour_ramp(depth, 0.0, depth_max))
