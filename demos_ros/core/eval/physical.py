"""Physical plausibility of bodies in a scene and of motion over time.

Shapes: B samples, K frames, V vertices, J joints, F feet.  A *body* is one
frame of one sample.

* **Non-collision and Contact** (PSI, Zhang et al. 2020; paper Tables 1, 2, 5),
  from the scene's signed distance (SDF, negative inside objects,
  :mod:`demos_ros.core.world.sdf`) at every vertex of every body:
  non-collision of a body = share of its vertices with SDF > 0; contact of a
  body = 1 when any vertex has SDF < ``tolerance`` (``EvalConfig.contact_tolerance``),
  else 0.  Both are averaged over bodies (fractions in [0, 1]; the table
  prints percent).
* **Foot skating**: a foot is *in contact* in a frame when its foot joint is
  less than ``contact_height`` above the surface under it
  (``EvalConfig.foot_contact_height``); its skating is the horizontal (x, y)
  displacement of that joint between two consecutive frames that are both in
  contact, m/frame.  The distribution over every such (foot, frame pair) is
  summarised by its p50 and p95 (the table prints cm/frame).
* **Joint step**: the largest displacement of any joint between two
  consecutive frames, m/frame (a speed bound: x FPS gives m/s).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from demos_ros.core.eval.checks import EvalInputError, as_array

__all__ = ["scene_sdf_at", "non_collision", "contact", "foot_skating", "skating_percentiles",
           "joint_step", "FOOT_JOINTS"]

#: SMPL-X joints whose height decides foot contact (left_foot, right_foot: the ball of each foot).
FOOT_JOINTS = (10, 11)


def scene_sdf_at(scene_distance: Callable[[np.ndarray], np.ndarray], points) -> np.ndarray:
    """Signed scene distance (...,) at points (..., 3), from a callable on (N, 3)
    such as :meth:`demos_ros.core.world.sdf.SDFGrid.distance`."""
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise EvalInputError(f"scene_sdf_at: points must end in an axis of 3, got shape {p.shape}")
    d = np.asarray(scene_distance(p.reshape(-1, 3)), dtype=np.float64)
    if d.size != p.size // 3:
        raise EvalInputError(f"scene_sdf_at: the scene distance returned {d.size} values for {p.size // 3} points")
    return d.reshape(p.shape[:-1])


def non_collision(sdf) -> np.ndarray:
    """(B,) mean over the K bodies of a sample of the share of vertices in free space
    (SDF > 0), from ``sdf (B, K, V)`` at every vertex."""
    d = as_array("non_collision: sdf", sdf, 3)
    return (d > 0).mean(axis=2).mean(axis=1)


def contact(sdf, tolerance: float) -> np.ndarray:
    """(B,) share of the K bodies of a sample that touch the scene: at least one vertex
    with SDF < ``tolerance`` (m), from ``sdf (B, K, V)``."""
    if tolerance < 0:
        raise EvalInputError(f"contact: tolerance must be >= 0 m, got {tolerance}")
    d = as_array("contact: sdf", sdf, 3)
    return (d.min(axis=2) < tolerance).mean(axis=1)


def foot_skating(feet, height, contact_height: float) -> np.ndarray:
    """Skating values (N,), m/frame: horizontal displacement of every foot between
    consecutive frames in which it is in contact (both frames below ``contact_height``).

    ``feet (B, K, F, 3)`` foot-joint positions (world), ``height (B, K, F)`` their
    height above the surface under them (the scene's signed distance at the
    joint, or z minus the floor height on a flat floor).
    """
    p = as_array("foot_skating: feet", feet, 4, (None, 3))
    h = as_array("foot_skating: height", height, 3)
    if h.shape != p.shape[:3]:
        raise EvalInputError(f"foot_skating: height {h.shape} does not match feet {p.shape[:3]}")
    if contact_height <= 0:
        raise EvalInputError(f"foot_skating: contact_height must be > 0 m, got {contact_height}")
    on = h < contact_height                                            # (B, K, F)
    both = on[:, 1:] & on[:, :-1]                                      # (B, K-1, F)
    step = np.linalg.norm(np.diff(p[..., :2], axis=1), axis=-1)        # (B, K-1, F) horizontal m/frame
    return step[both]


def skating_percentiles(values, q=(50.0, 95.0)) -> tuple[float, ...]:
    """Percentiles ``q`` of skating values (N,); NaN for each when no foot was in contact."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0:
        return tuple(float("nan") for _ in q)
    return tuple(float(x) for x in np.percentile(v, q))


def joint_step(joints) -> np.ndarray:
    """(B,) largest frame-to-frame displacement of any joint, m/frame, of ``joints (B, K, J, 3)``
    (0 for K = 1)."""
    p = as_array("joint_step: joints", joints, 4, (None, 3))
    if p.shape[1] < 2:
        return np.zeros(p.shape[0])
    return np.linalg.norm(np.diff(p, axis=1), axis=-1).max(axis=(1, 2))   # (B,)
