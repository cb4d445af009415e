"""Reference predictors that need no network: what any learned model must beat.

From the observed body at frame T (and the frame before it) each predicts
the next K frames:

* :func:`constant_velocity_route` — the pelvis keeps its last velocity
  ``t_T - t_{T-1}`` and the root keeps its last angular velocity
  ``R_T R_{T-1}^T`` (per frame);
* :func:`static_route` — the body stays where it is, facing the same way;
* :func:`held_pose` — the pose parameters of frame T repeated (both
  predictors hold the pose).

Shapes: B samples, K future frames.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.eval.checks import as_array

__all__ = ["constant_velocity_route", "static_route", "held_pose"]


def constant_velocity_route(t_prev, t0, r_prev, r0, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Route ``t (B, K, 3)``, ``r6 (B, K, 6)`` of frames T+1..T+K at constant linear and angular
    velocity, from ``t_prev``, ``t0`` (B, 3) and ``r_prev``, ``r0`` (B, 6) at frames T-1 and T."""
    tp, t0 = as_array("t_prev", t_prev, 2, (3,)), as_array("t0", t0, 2, (3,))
    Rp, R0 = rotations.rot6d_to_matrix(as_array("r_prev", r_prev, 2, (6,))), rotations.rot6d_to_matrix(
        as_array("r0", r0, 2, (6,)))                                              # (B, 3, 3)
    i = np.arange(1, K + 1, dtype=np.float64)                                    # (K,)
    t = t0[:, None] + i[None, :, None] * (t0 - tp)[:, None]                      # (B, K, 3)
    w = rotations.matrix_to_axis_angle(R0 @ np.swapaxes(Rp, 1, 2))               # (B, 3) rotation per frame
    dR = rotations.axis_angle_to_matrix(i[None, :, None] * w[:, None])           # (B, K, 3, 3)
    r6 = rotations.matrix_to_rot6d(dR @ R0[:, None])                              # (B, K, 6)
    return t, r6


def static_route(t0, r0, K: int) -> tuple[np.ndarray, np.ndarray]:
    """Route ``t (B, K, 3)``, ``r6 (B, K, 6)``: the body at frame T held for K frames."""
    t0, r0 = as_array("t0", t0, 2, (3,)), as_array("r0", r0, 2, (6,))
    return np.repeat(t0[:, None], K, axis=1), np.repeat(r0[:, None], K, axis=1)


def held_pose(x0, K: int) -> np.ndarray:
    """``x0 (B, ...)`` of frame T repeated: ``(B, K, ...)``."""
    x0 = np.asarray(x0)
    return np.repeat(x0[:, None], K, axis=1)
