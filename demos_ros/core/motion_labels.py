"""Per-frame labels derived from a motion's arrays: phase step ω, goal frames, motion kind.

Pure functions over numpy arrays, shared by whoever makes a
:class:`~demos_ros.core.record.MotionRecord` (the procedural generator, the
synthetic test walks) and by the record itself (:meth:`MotionRecord.goals`).
Shapes: T frames of one motion.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.constants import AnchorState

#: Activities a motion may be labelled with (index = the dataset's ``motion_kind`` code).
MOTION_KINDS = ("idle", "walk", "sit", "lie", "mixed")

#: Segment names of a procedural motion that are rests (a goal is reached there).
REST_SEGMENTS = ("idle", "sit_idle", "lie_idle")


def phase_steps(phase: np.ndarray, state: np.ndarray) -> np.ndarray:
    """(T,) float32 omega: phase advance per frame ((phase[i] - phase[i-1]) mod 1) on
    locomotion frames, 0 elsewhere; a walk's first frame takes its second frame's step."""
    (T,) = phase.shape
    loco = state == AnchorState.LOCOMOTION
    d = np.mod(np.diff(phase.astype(np.float64)), 1.0)                # (T-1,) step into frame i+1
    omega = np.zeros(T)
    omega[1:] = np.where(loco[1:] & loco[:-1], d, 0.0)
    first = np.flatnonzero(loco & ~np.concatenate([[False], loco[:-1]]))   # first frames of walks
    nxt = np.minimum(first + 1, T - 1)
    omega[first] = np.where(loco[nxt] & (nxt > first), omega[nxt], 0.0)
    return omega.astype(np.float32)


def rest_goal_frames(t: np.ndarray, state: np.ndarray, fps: float, rest_speed: float = 0.1,
                     min_rest_frames: int = 10) -> np.ndarray:
    """(T,) int64 goal frame of every frame: the arrival at the next rest.

    A *rest* is a run of at least ``min_rest_frames`` frames in which the
    pelvis ``t (T, 3)`` moves slower than ``rest_speed`` m/s and the state is
    idle, sitting or lying (a standing spot, a seat, a bed).  The goal of
    frame f is the first frame of the first rest that starts after f: a body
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
    rest = (speed < rest_speed) & (state >= 0) & (state != AnchorState.LOCOMOTION)   # (T,) resting states
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rest.astype(np.int8), [0]])))
    run_start, run_end = edges[0::2], edges[1::2]                     # rest runs [start, end)
    keep = (run_end - run_start) >= min_rest_frames
    run_start = run_start[keep]
    nxt = np.searchsorted(run_start, np.arange(T), side="right")      # (T,) first run starting after f
    return np.where(nxt < len(run_start), run_start[np.minimum(nxt, len(run_start) - 1)], T - 1).astype(np.int64)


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


def valid_goal_frames(goal: np.ndarray, state: np.ndarray) -> np.ndarray:
    """(T,) int64 goal frames moved off invalid frames.

    A goal that falls on an invalid frame (``state == -1``; e.g. the last
    frame of a motion that ends in invalid frames with no rest after them)
    moves back to the last valid frame at or before it.  Goals with no valid
    frame at or before them stay as they are.
    """
    goal = np.asarray(goal, np.int64)
    valid = np.asarray(state) != AnchorState.INVALID                   # (T,)
    if len(goal) == 0:
        return goal
    last_valid = np.maximum.accumulate(np.where(valid, np.arange(len(valid)), -1))   # (T,) -1: none yet
    moved = last_valid[goal]                                          # (T,) last valid frame <= goal
    return np.where(valid[goal] | (moved < 0), goal, moved).astype(np.int64)


def motion_kind(state: np.ndarray, segments=()) -> str:
    """Kind of a motion, the most involved activity in it (lie > sit > walk > idle),
    from its states ``(T,)`` and segment names."""
    names = " ".join(str(s[0]) for s in segments).lower()
    if (state == AnchorState.LYING).any() or "lie" in names or "lying" in names:
        return "lie"
    if (state == AnchorState.SITTING).any() or "sit" in names:
        return "sit"
    if (state == AnchorState.LOCOMOTION).any() or "walk" in names:
        return "walk"
    return "idle"
