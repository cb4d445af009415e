"""Sampling diversity: how far apart several samples drawn for one condition are.

GoalNet and PoseNet are CVAEs: for one condition (scene, start body, goal)
they give a different motion for every latent z drawn.  The spread of those
samples is the mean pairwise distance (APD, as in DLow / HMP):

    APD = mean over conditions b, over pairs i != j of the S samples,
          of mean over frames (and points) of |x_b,i - x_b,j|₂

in the units of the samples (m for goal positions or joints, latent units
for θp).  One sample per condition, or identical samples, give 0.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.eval.checks import EvalInputError, as_array

__all__ = ["mean_pairwise_distance"]


def mean_pairwise_distance(samples) -> np.ndarray:
    """(B,) mean pairwise distance between the S samples of each condition.

    ``samples (B, S, ..., C)``: B conditions, S >= 2 samples each, any axes
    in between (frames K, joints J) averaged over, the last axis C the vector
    whose Euclidean norm is the distance (3 for positions, 32 for θp).
    """
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim < 3:
        raise EvalInputError(f"mean_pairwise_distance: expected (B, S, ..., C), got shape {x.shape}")
    x = as_array("mean_pairwise_distance: samples", x, x.ndim)
    B, S = x.shape[:2]
    if S < 2:
        raise EvalInputError(f"mean_pairwise_distance: need at least 2 samples per condition, got {S}")
    flat = x.reshape(B, S, -1, x.shape[-1])                            # (B, S, N, C)
    d = np.linalg.norm(flat[:, :, None] - flat[:, None, :], axis=-1)   # (B, S, S, N)
    d = d.mean(axis=-1)                                                # (B, S, S) per pair
    off = ~np.eye(S, dtype=bool)
    return d[:, off].mean(axis=1)                                      # (B,)
