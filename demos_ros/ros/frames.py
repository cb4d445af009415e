"""Static transforms from sensor frames into the world frame, given as node parameters (no tf2 here).

tf2 does not install with the pip ROS wheels, so a node that must move clouds
or goals from a sensor's frame into its world frame reads one static
transform per source frame from its parameters::

    source_frames: ["camera_optical"]
    transform:
      camera_optical: [0.0, 0.0, 1.2, -0.5, 0.5, -0.5, 0.5]   # x y z (m), qx qy qz qw

Each 7-vector is the pose of the source frame in the world frame (the
transform that maps a point given in the source frame to the world frame,
``p_world = R(q) p_source + t``).  The example is a camera 1.2 m above the
world origin whose optical frame is y-down, z-forward (REP-103's optical
convention) looking along world +x.  A message in the world frame (or with an
empty ``frame_id``) is used as it is; a message in a frame that has no
transform is reported and skipped by the node.

Mapping onto tf2: the 7 numbers are those of ``ros2 run tf2_ros
static_transform_publisher --x X --y Y --z Z --qx QX --qy QY --qz QZ --qw QW
--frame-id <world_frame> --child-frame-id <source frame>`` (and of a
``geometry_msgs/TransformStamped`` with ``header.frame_id = <world_frame>``,
``child_frame_id = <source frame>`` on ``/tf_static``); where tf2 exists the
same lookup is ``buffer.lookup_transform(<world_frame>, <source frame>,
Time())``, applied with ``tf2_sensor_msgs.do_transform_cloud``.  Only static
transforms are supported: a moving sensor needs a real tf tree.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from demos_ros.core import rotations

__all__ = ["FrameError", "StaticTransform", "FrameMap", "parse_transform", "valid_frame_name"]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")   # a ROS parameter name part (and a tf frame id without '/')


class FrameError(ValueError):
    """A frame that cannot be used: unknown, badly named, or a transform that is no rigid motion."""


@dataclass(frozen=True)
class StaticTransform:
    """The pose of a source frame in the world frame: p_world = R p_source + t."""

    t: np.ndarray      # (3,) float64 translation, m
    R: np.ndarray      # (3, 3) float64 rotation

    def apply(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) points in the source frame -> (N, 3) float32 points in the world frame."""
        out = np.asarray(points, np.float32) @ self.R.T.astype(np.float32)     # (N, 3)
        out += self.t.astype(np.float32)
        return out

    def apply_pose(self, position: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A pose (position (3,), rotation (3, 3)) in the source frame, in the world frame."""
        return self.R @ position + self.t, self.R @ R


def valid_frame_name(name: str) -> bool:
    """True for a frame id usable as a parameter name: a letter, then letters, digits, '_'."""
    return bool(_NAME.match(name))


def parse_transform(frame: str, values: Sequence[float]) -> StaticTransform:
    """A :class:`StaticTransform` of ``[x, y, z, qx, qy, qz, qw]``; the quaternion is normalised.

    Raises :class:`FrameError` for a wrong length, a non-finite number or a zero quaternion.
    """
    v = np.asarray(list(values), np.float64)
    if v.shape != (7,):
        raise FrameError(f"transform.{frame}: expected 7 numbers [x, y, z, qx, qy, qz, qw], got {len(v)}")
    if not np.isfinite(v).all():
        raise FrameError(f"transform.{frame}: {v.tolist()} holds NaN or inf")
    q = v[[6, 3, 4, 5]]                                                        # (4,) w, x, y, z
    n = float(np.linalg.norm(q))
    if not n > 1e-9 or not math.isfinite(n):
        raise FrameError(f"transform.{frame}: quaternion (qx, qy, qz, qw) = {v[3:].tolist()} is zero; "
                         "the identity is [0, 0, 0, 1]")
    return StaticTransform(v[:3].copy(), np.asarray(rotations.quaternion_to_matrix(q / n), np.float64))


class FrameMap:
    """The world frame and the static transforms of the source frames (see the module docstring)."""

    def __init__(self, world_frame: str, transforms: Mapping[str, StaticTransform]) -> None:
        self.world_frame = world_frame
        self._transforms = dict(transforms)

    @property
    def source_frames(self) -> list[str]:
        return sorted(self._transforms)

    def to_world(self, frame_id: str):
        """None for the world frame (and an empty frame id), else the frame's transform.

        Raises :class:`FrameError` for a frame without a transform, naming the frames there are.
        """
        frame = frame_id.lstrip("/")
        if frame in ("", self.world_frame):
            return None
        tf = self._transforms.get(frame)
        if tf is None:
            known = ", ".join([self.world_frame] + self.source_frames)
            raise FrameError(f"frame '{frame_id}' is neither the world frame nor a source frame with a static "
                             f"transform (known: {known}); add it to 'source_frames' and set "
                             f"'transform.{frame or '<frame>'}' = [x, y, z, qx, qy, qz, qw]")
        return tf

    def points_to_world(self, frame_id: str, points: np.ndarray) -> np.ndarray:
        """(N, 3) points in ``frame_id`` -> world frame (the same array for the world frame)."""
        tf = self.to_world(frame_id)
        return points if tf is None else tf.apply(points)
