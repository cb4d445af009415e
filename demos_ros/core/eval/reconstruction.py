"""Reconstruction errors between predicted and ground-truth motions (paper §4, Tables 1, 2, 5).

Shapes: B samples (one condition each), K future frames (k = 60), J joints,
V vertices.  Every function returns one value per sample, ``(B,)``, averaged
over the sample's frames; the driver averages over samples.

Conventions (those of the paper's tables, which follow Wang et al. 2021,
whose code takes ``mean(|prediction - truth|)`` over every component):

* **Transl L1** (:func:`transl_l1`): mean absolute error of the world pelvis
  position t over frames and the 3 axes, metres (the table prints cm).
* **Orient L1** (:func:`orient_l1`): mean absolute error of the 6-D root
  orientation r over frames and its 6 components, unitless (the table
  prints x100).
* **Pose L1** (:func:`pose_l1`): mean absolute error of the body-pose
  parameters over frames and components: the pose-prior latent θp ∈ R^32 in
  the paper (unitless, the table prints x100).
* **MPJPE / MPVPE** (:func:`mpjpe`, :func:`mpvpe`): mean Euclidean distance
  between corresponding joints / vertices, in **millimetres**.  By default
  **global**: both bodies in the world frame, so a route error shows up here
  too — the paper's convention (a prediction is judged against the recorded
  future as the viewer sees it).  ``root_relative=True`` subtracts each
  frame's pelvis (joint 0) from both first: pose error alone, unchanged when
  the prediction is translated.  The paper's tables print these in cm
  (divide the mm values by 10 to compare).
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.constants import ROT6D_DIM
from demos_ros.core.eval.checks import EvalInputError, as_pair

__all__ = ["transl_l1", "orient_l1", "pose_l1", "mpjpe", "mpvpe", "position_error_mm"]

M_TO_MM = 1000.0


def transl_l1(pred_t, gt_t) -> np.ndarray:
    """(B,) mean |t̂ - t| over frames and axes, m.  ``pred_t``, ``gt_t`` (B, K, 3) world pelvis."""
    p, g = as_pair("transl_l1", pred_t, gt_t, 3, (3,))
    return np.abs(p - g).mean(axis=(1, 2))


def orient_l1(pred_r6, gt_r6) -> np.ndarray:
    """(B,) mean |r̂ - r| over frames and the 6 components.  ``pred_r6``, ``gt_r6`` (B, K, 6)."""
    p, g = as_pair("orient_l1", pred_r6, gt_r6, 3, (ROT6D_DIM,))
    return np.abs(p - g).mean(axis=(1, 2))


def pose_l1(pred_pose, gt_pose) -> np.ndarray:
    """(B,) mean |θ̂ - θ| over frames and components of pose parameters (B, K, D):
    the latent θp (D = 32) for the paper's column, or any other flat pose vector."""
    p, g = as_pair("pose_l1", pred_pose, gt_pose, 3)
    return np.abs(p - g).mean(axis=(1, 2))


def position_error_mm(name: str, pred, gt, root_relative: bool, root_index: int = 0,
                      pred_root=None, gt_root=None) -> np.ndarray:
    """(B,) mean Euclidean error (mm) between point sets (B, K, N, 3).

    With ``root_relative`` the root of each frame is subtracted from its own
    body first: point ``root_index`` of the set, or ``pred_root`` / ``gt_root``
    (B, K, 3) when given (vertices have no root of their own: pass the pelvis).
    """
    p, g = as_pair(name, pred, gt, 4, (None, 3))
    if root_relative:
        if pred_root is None and gt_root is None:
            pr, gr = p[:, :, root_index:root_index + 1], g[:, :, root_index:root_index + 1]   # (B, K, 1, 3)
        elif pred_root is not None and gt_root is not None:
            pr, gr = as_pair(f"{name} root", pred_root, gt_root, 3, (3,))
            if pr.shape != p.shape[:2] + (3,):
                raise EvalInputError(f"{name}: roots {pr.shape} do not match points {p.shape}")
            pr, gr = pr[:, :, None], gr[:, :, None]                                           # (B, K, 1, 3)
        else:
            raise EvalInputError(f"{name}: give both pred_root and gt_root, or neither")
        p, g = p - pr, g - gr
    return np.linalg.norm(p - g, axis=-1).mean(axis=(1, 2)) * M_TO_MM


def mpjpe(pred_joints, gt_joints, root_relative: bool = False) -> np.ndarray:
    """(B,) mean per-joint position error, mm, of joints (B, K, J, 3); global unless
    ``root_relative`` (then joint 0, the pelvis, is subtracted per frame)."""
    return position_error_mm("mpjpe", pred_joints, gt_joints, root_relative)


def mpvpe(pred_vertices, gt_vertices, root_relative: bool = False, pred_pelvis=None, gt_pelvis=None) -> np.ndarray:
    """(B,) mean per-vertex position error, mm, of vertices (B, K, V, 3); global unless
    ``root_relative`` (then the pelvis ``pred_pelvis`` / ``gt_pelvis`` (B, K, 3) is subtracted)."""
    if root_relative and (pred_pelvis is None or gt_pelvis is None):
        raise EvalInputError("mpvpe: root_relative needs pred_pelvis and gt_pelvis (B, K, 3)")
    return position_error_mm("mpvpe", pred_vertices, gt_vertices, root_relative,
                             pred_root=pred_pelvis if root_relative else None,
                             gt_root=gt_pelvis if root_relative else None)
