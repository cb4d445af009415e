"""Sample windows of a motion: starting frames every ``stride`` frames (paper §4.1),
the train/test split by scene.  Pure functions over arrays.  (A window's goal,
ω and the motion kind are record labels: :mod:`demos_ros.core.record`.)
"""
from __future__ import annotations

import numpy as np


def window_starts(state: np.ndarray, horizon: int, stride: int) -> np.ndarray:
    """Starting frames T (S,) int64 of the samples of one motion.

    ``state (T_m,)`` are the motion's anchor states (-1 = invalid).  A start
    T is a multiple of ``stride``, its window T .. T + horizon lies inside the
    motion, and no frame of the window is invalid (the paper excludes invalid
    poses from training and testing).
    """
    (T_m,) = state.shape
    if T_m < horizon + 1:
        return np.zeros(0, np.int64)
    starts = np.arange(0, T_m - horizon, stride, dtype=np.int64)   # (S,) T + horizon <= T_m - 1
    invalid = np.concatenate([[0], np.cumsum(state < 0)])           # (T_m + 1,) invalid frames before i
    bad = invalid[starts + horizon + 1] - invalid[starts]            # (S,) invalid frames in the window
    return starts[bad == 0]


def split_scenes(num_scenes: int, test_fraction: float, seed: int) -> np.ndarray:
    """(num_scenes,) array of "train"/"test": a random ``test_fraction`` of the scenes
    (at least one when there are two or more scenes and the fraction is > 0) is
    held out, deterministic for ``seed``.  No scene is in both splits."""
    split = np.full(num_scenes, "train", dtype=object)
    if num_scenes < 2 or test_fraction <= 0:
        return split
    n_test = min(num_scenes - 1, max(1, int(round(num_scenes * test_fraction))))
    order = np.random.default_rng(seed).permutation(num_scenes)
    split[order[:n_test]] = "test"
    return split
