"""How a body travels: facing against the direction of travel, turning rate, acceleration, head jerk.

Pure numpy over world joints ``(T, 55, 3)`` (SMPL-X order, z up) at ``fps``
frames per second.  Shapes: T frames.

* **Facing** of the body: the horizontal normal of the hip line (right hip to
  left hip turned by -90 deg: the way the pelvis faces).
* **Direction of travel**: the direction of the pelvis's horizontal velocity
  (central differences).
* **Facing error**: ``|facing - direction of travel|`` (deg) on the frames
  where the pelvis moves faster than ``min_speed`` (m/s); people walk
  forwards, so it stays within ~30 deg (walking sideways or backwards shows
  as 60-180 deg).
* **Heading change**: how far the direction of travel turns from one frame
  to the next (deg/frame), on frames where both neighbours move faster than
  ``min_speed``; real turns spread over steps (<= 10 deg/frame at 30 FPS).
* **Horizontal acceleration** of the pelvis (m/s^2) and **head jerk**: the
  norm of the third difference of the head joint (m/s^3).
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import FPS
from demos_ros.core.eval.checks import EvalInputError, as_array

__all__ = ["facing_yaw", "pelvis_velocity", "facing_error_deg", "heading_change_deg",
           "horizontal_acceleration", "head_jerk", "travel_figures", "wrap_angle",
           "PELVIS", "LEFT_HIP", "RIGHT_HIP", "HEAD"]

PELVIS = JOINT_INDEX["pelvis"]
LEFT_HIP, RIGHT_HIP = JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"]
HEAD = JOINT_INDEX["head"]


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles (rad) into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=np.float64), 2.0 * np.pi)


def _joints(joints, min_frames: int) -> np.ndarray:
    j = as_array("joints", joints, 3, (None, 3))
    if j.shape[0] < min_frames:
        raise EvalInputError(f"joints: need at least {min_frames} frames, got {j.shape[0]}")
    return j


def facing_yaw(joints: np.ndarray, left: int = LEFT_HIP, right: int = RIGHT_HIP) -> np.ndarray:
    """(T,) yaw (rad, unwrapped) of the horizontal normal of the line from joint ``right``
    to joint ``left`` (the hips by default: where the pelvis faces)."""
    d = joints[:, left, :2] - joints[:, right, :2]                 # (T, 2) right -> left
    return np.unwrap(np.arctan2(-d[:, 0], d[:, 1]))                 # forward = lateral turned by -90 deg


def pelvis_velocity(joints: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(T, 2) horizontal pelvis velocity, m/s (central differences, one-sided at the ends)."""
    return np.gradient(joints[:, PELVIS, :2], axis=0) * fps


def facing_error_deg(joints, fps: float = FPS, min_speed: float = 0.3) -> np.ndarray:
    """(M,) deg between the facing and the direction of travel on the M frames faster than
    ``min_speed`` m/s."""
    j = _joints(joints, 2)
    v = pelvis_velocity(j, fps)                                      # (T, 2)
    moving = np.linalg.norm(v, axis=1) > min_speed
    travel = np.arctan2(v[:, 1], v[:, 0])
    return np.rad2deg(np.abs(wrap_angle(facing_yaw(j) - travel)))[moving]


def heading_change_deg(joints, fps: float = FPS, min_speed: float = 0.3) -> np.ndarray:
    """(M,) deg the direction of travel turns between consecutive frames, where both move
    faster than ``min_speed`` m/s."""
    j = _joints(joints, 2)
    v = pelvis_velocity(j, fps)                                      # (T, 2)
    moving = np.linalg.norm(v, axis=1) > min_speed
    travel = np.arctan2(v[:, 1], v[:, 0])
    both = moving[1:] & moving[:-1]                                  # (T-1,)
    return np.rad2deg(np.abs(wrap_angle(np.diff(travel))))[both]


def horizontal_acceleration(joints, fps: float = FPS) -> np.ndarray:
    """(T-2,) norm of the pelvis's horizontal acceleration, m/s^2 (second differences)."""
    j = _joints(joints, 3)
    return np.linalg.norm(np.diff(j[:, PELVIS, :2], 2, axis=0), axis=1) * fps ** 2


def head_jerk(joints, fps: float = FPS) -> np.ndarray:
    """(T-3,) norm of the head joint's jerk, m/s^3 (third differences)."""
    j = _joints(joints, 4)
    return np.linalg.norm(np.diff(j[:, HEAD], 3, axis=0), axis=1) * fps ** 3


def _pct(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if len(x) else 0.0


def travel_figures(joints, fps: float = FPS, min_speed: float = 0.3, max_facing_deg: float = 30.0) -> dict:
    """The figures above for one motion ``joints (T, 55, 3)``, as a flat dict.

    Keys: ``facing_error_max_deg``, ``facing_error_p95_deg``,
    ``facing_over_share`` (share of moving frames facing more than
    ``max_facing_deg`` off), ``heading_change_max_deg``,
    ``heading_change_p99_deg``, ``heading_kinks`` (frames turning more than
    10 deg), ``accel_max``, ``accel_p99`` (m/s^2), ``head_jerk_p99`` (m/s^3),
    ``moving_frames``.
    """
    j = _joints(joints, 4)
    err = facing_error_deg(j, fps, min_speed)
    turn = heading_change_deg(j, fps, min_speed)
    acc = horizontal_acceleration(j, fps)
    return {"facing_error_max_deg": float(err.max()) if len(err) else 0.0,
            "facing_error_p95_deg": _pct(err, 95),
            "facing_over_share": float(np.mean(err > max_facing_deg)) if len(err) else 0.0,
            "heading_change_max_deg": float(turn.max()) if len(turn) else 0.0,
            "heading_change_p99_deg": _pct(turn, 99),
            "heading_kinks": int(np.sum(turn > 10.0)),
            "accel_max": float(acc.max()), "accel_p99": _pct(acc, 99),
            "head_jerk_p99": _pct(head_jerk(j, fps), 99),
            "moving_frames": int(len(err))}
