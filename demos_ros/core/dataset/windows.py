"""Sample windows of a motion: starting frames every ``stride`` frames (paper §4.1),
the train/test split by scene.  Pure functions over arrays.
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


def rest_goal_frames(t: np.ndarray, state: np.ndarray, fps: float, rest_speed: float = 0.1,
                     min_rest_frames: int = 10) -> np.ndarray:
    """(T,) int64 goal frame of every frame: the arrival at the next rest.

    A *rest* is a run of at least ``min_rest_frames`` frames in which the
    pelvis moves slower than ``rest_speed`` m/s and the state is idle,
    sitting or lying (a standing spot, a seat, a bed).  The goal of frame f
    is the first frame of the first rest that starts after f: a body
    standing before a walk aims at where the walk ends, a body standing in
    front of a seat aims at being seated.  Frames after the last rest's
    start take the motion's last frame.
    """
    (T,) = state.shape
    if T == 0:
        return np.zeros(0, np.int64)
    speed = np.zeros(T)
    if T > 1:
        speed = np.linalg.norm(np.gradient(np.asarray(t, np.float64), axis=0), axis=1) * fps   # (T,) m/s
    rest = (speed < rest_speed) & (state >= 0) & (state != 1)         # (T,) not locomotion, not invalid
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rest.astype(np.int8), [0]])))
    run_start, run_end = edges[0::2], edges[1::2]                     # rest runs [start, end)
    keep = (run_end - run_start) >= min_rest_frames
    run_start = run_start[keep]
    nxt = np.searchsorted(run_start, np.arange(T), side="right")      # (T,) first run starting after f
    return np.where(nxt < len(run_start), run_start[np.minimum(nxt, len(run_start) - 1)], T - 1).astype(np.int64)


def phase_steps(phase: np.ndarray, state: np.ndarray) -> np.ndarray:
    """(T,) float32 omega: phase advance per frame ((phase[i] - phase[i-1]) mod 1) on
    locomotion frames, 0 elsewhere; a walk's first frame takes its second frame's step."""
    (T,) = phase.shape
    loco = state == 1
    d = np.mod(np.diff(phase.astype(np.float64)), 1.0)                # (T-1,) step into frame i+1
    omega = np.zeros(T)
    omega[1:] = np.where(loco[1:] & loco[:-1], d, 0.0)
    first = np.flatnonzero(loco & ~np.concatenate([[False], loco[:-1]]))   # first frames of walks
    nxt = np.minimum(first + 1, T - 1)
    omega[first] = np.where(loco[nxt] & (nxt > first), omega[nxt], 0.0)
    return omega.astype(np.float32)


#: Segment names of a motion generator record that are rests (a goal is reached there).
REST_SEGMENTS = ("idle", "sit_idle", "lie_idle")


def segment_goal_frames(segments, T: int, min_rest_frames: int = 30) -> np.ndarray:
    """(T,) int64 goal frames from named segments [(name, first frame, frame count)].

    Rests are segments named in :data:`REST_SEGMENTS` lasting at least
    ``min_rest_frames`` (1 s; shorter pauses, such as a moment seated on a
    bed's edge before lying down, are part of the way to the goal).  The goal
    of frame f is the first frame of the first rest that starts after f; the
    last frame when none follows.
    """
    starts = np.array(sorted(int(a) for name, a, n in segments
                             if name in REST_SEGMENTS and int(n) >= min_rest_frames), dtype=np.int64)
    nxt = np.searchsorted(starts, np.arange(T), side="right")       # (T,) first rest starting after f
    if len(starts) == 0:
        return np.full(T, T - 1, np.int64)
    return np.where(nxt < len(starts), starts[np.minimum(nxt, len(starts) - 1)], T - 1).astype(np.int64)
