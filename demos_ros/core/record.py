"""One body sequence: the motion record every part of demos_ros reads and writes.

A :class:`MotionRecord` holds T frames of one SMPL-X body at ``fps`` frames
per second in the REP-103 world frame (metres, z up; body frame x forward,
y left, z up).  The procedural generator produces it, the dataset writer
stores it (one ``frame_*`` array per field, :mod:`demos_ros.core.dataset.format`),
the reader returns it, ``demos_ros.ros.body_msgs`` encodes it as
``BodyFrame`` / ``Motion`` messages, and the networks consume it, B at a time,
as a :class:`RecordBatch`.  T = 1 is a single instant, T = k = 60 the latent
motion buffer S̈_T or a hypothesised motion Ŝ_T.

Fields (paper §3.1 symbols, the dataset format's names):

=============  ==============  =======  ==============================================
field          shape           dtype    meaning
=============  ==============  =======  ==============================================
t              (T, 3)          float32  world position of the pelvis joint, m
r6             (T, 6)          float32  r: world root orientation, 6-D (first two
                                        columns of R, :mod:`demos_ros.core.rotations`)
betas          (10,)           float32  β, shared by all frames
body_pose      (T, 21, 3)      float32  SMPL-X joints 1..21, axis-angle, rad
hand_pca       (T, 2, 12)      float32  θh, [left, right] hand PCA coefficients
state          (T,)            int8     :class:`AnchorState`, -1 = invalid frame
phase          (T,)            float32  locomotion phase in [0, 1), 0 outside locomotion
omega          (T,)            float32  ω, phase step per frame (cycles/frame)
body_latent    (T, 32) | None  float32  θp, pose-prior latent of body_pose
goal_frame     (T,) | None     int64    frame holding each frame's goal; None = the
                                        arrival at the next rest (:meth:`goals`)
fps, kind      scalars                  frame rate (Hz); activity, one of
                                        :data:`MOTION_KINDS`
=============  ==============  =======  ==============================================

Optional fields, None unless whoever made the record has them:

* ``labels``: a :class:`ProceduralLabels` (planned contacts, knee flexion,
  named segments, scene id, seed): ground truth only the procedural
  generator knows; it is not stored in the dataset.
* ``hand_pose (T, 2, 15, 3)`` decoded θh, ``joints (T, 55, 3)`` world joint
  positions and ``frame_index (T,)``: what a body-model pass adds
  (:mod:`demos_ros.core.body.sequence`) and what ``BodyFrame`` messages carry.

Construction validates every field (shape, finiteness, codes) and raises
:class:`RecordError` naming it, so a bad frame reaches neither the dataset nor
a publisher.  The phase is guaranteed in [0, 1): values outside it are
wrapped once here (a float64 ``mod 1`` cast to float32 can give exactly 1.0).

The labels a record maker derives from the arrays are pure functions here
too: :func:`phase_steps` (ω), :func:`segment_goal_frames` and
:func:`rest_goal_frames` (goal frames), :func:`valid_goal_frames` and
:func:`motion_kind`.
"""
from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.constants import (
    BODY_LATENT_DIM, FPS, NUM_BETAS, NUM_BODY_JOINTS, NUM_HAND_JOINTS, NUM_HAND_PCA, NUM_JOINTS, NUM_STATES,
    ROT6D_DIM, AnchorState,
)

__all__ = ["MOTION_KINDS", "Motion", "MotionKind", "MotionRecord", "ProceduralLabels", "RecordBatch",
           "RecordError", "motion_kind", "phase_steps", "rest_goal_frames", "segment_goal_frames",
           "valid_goal_frames"]


# --- per-frame labels derived from a motion's arrays (pure functions, T frames) ----------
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


def segment_goal_frames(segments, T: int, min_rest_frames: int = int(FPS)) -> np.ndarray:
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


# --- the record -----------------------------------------------------------------------
class RecordError(ValueError):
    """A motion record has a wrong shape, a non-finite value or a bad code (the message names the field)."""


class MotionKind(enum.IntEnum):
    """What a motion is to its consumer (``Motion.KIND_*``)."""

    LATENT = 0       # latent motion S̈_T; frame 0 is the execution frame
    HYPOTHESIS = 1   # hypothesised motion Ŝ_T
    RECORDED = 2     # ground truth or recorded motion


@dataclass(frozen=True)
class _Spec:
    tail: tuple[int, ...]      # shape after the per-frame axis
    dtype: type
    optional: bool = False


#: Per-frame fields: shape after the frame axis, dtype (see the module docstring).
FRAME_FIELDS = {
    "t": _Spec((3,), np.float32),
    "r6": _Spec((ROT6D_DIM,), np.float32),
    "body_pose": _Spec((NUM_BODY_JOINTS, 3), np.float32),
    "hand_pca": _Spec((2, NUM_HAND_PCA), np.float32),
    "state": _Spec((), np.int8),
    "phase": _Spec((), np.float32),
    "omega": _Spec((), np.float32),
    "body_latent": _Spec((BODY_LATENT_DIM,), np.float32, optional=True),
    "goal_frame": _Spec((), np.int64, optional=True),
    "hand_pose": _Spec((2, NUM_HAND_JOINTS, 3), np.float32, optional=True),
    "joints": _Spec((NUM_JOINTS, 3), np.float32, optional=True),
    "frame_index": _Spec((), np.int64, optional=True),
}
_STATE_CODES = tuple(int(s) for s in AnchorState)
_MAX_FRAME_INDEX = 2**32 - 1          # BodyFrame.frame_index is a uint32


def _field(owner: str, name: str, value, shape: tuple[int, ...], dtype) -> np.ndarray:
    """``value`` as a contiguous ``dtype`` array of ``shape``; RecordError naming the field otherwise."""
    raw = np.asarray(value)
    if raw.shape != shape:
        raise RecordError(f"{owner}.{name}: expected shape {shape}, got {raw.shape}")
    if raw.dtype.kind not in "biuf":
        raise RecordError(f"{owner}.{name}: expected numbers, got dtype {raw.dtype}")
    if raw.dtype.kind == "f" and not np.isfinite(raw).all():
        bad = np.argwhere(~np.isfinite(raw))[0].tolist()
        raise RecordError(f"{owner}.{name}: non-finite value (NaN or inf) at index {bad}; every field must be finite")
    if np.issubdtype(dtype, np.integer) and raw.dtype.kind == "f" and (raw != np.round(raw)).any():
        raise RecordError(f"{owner}.{name}: expected integers, got fractional values")
    return np.ascontiguousarray(raw, dtype=dtype)


def _state(owner: str, value, shape) -> np.ndarray:
    s = _field(owner, "state", value, shape, np.int64)
    ok = np.isin(s, _STATE_CODES)
    if not ok.all():
        at = np.argwhere(~ok)[0].tolist()
        raise RecordError(f"{owner}.state: value {int(s[tuple(at)])} at frame {at} is not one of "
                          f"{[f'{a.name}={a.value}' for a in AnchorState]}")
    return s.astype(np.int8)


def _phase(owner: str, value, shape) -> np.ndarray:
    """Phase in [0, 1): out-of-range values wrapped (mod 1; float32 rounding of 1 - ε gives 0)."""
    p = _field(owner, "phase", value, shape, np.float32)
    out = (p < 0) | (p >= 1)
    if out.any():
        wrapped = np.mod(p[out].astype(np.float64), 1.0).astype(np.float32)
        p = p.copy()
        p[out] = np.where(wrapped >= 1.0, np.float32(0.0), wrapped)
    return p


def _validate_frames(obj, owner: str, lead: tuple[int, ...]) -> None:
    """Check and convert every per-frame field of ``obj`` (leading axes ``lead``: (T,) or (B, T))."""
    set_ = lambda k, v: object.__setattr__(obj, k, v)  # noqa: E731 (frozen dataclass)
    for name, spec in FRAME_FIELDS.items():
        if not hasattr(obj, name):
            continue
        value = getattr(obj, name)
        if value is None:
            if not spec.optional:
                raise RecordError(f"{owner}.{name}: required, got None")
            continue
        shape = lead + spec.tail
        if name == "state":
            set_(name, _state(owner, value, shape))
        elif name == "phase":
            set_(name, _phase(owner, value, shape))
        else:
            set_(name, _field(owner, name, value, shape, spec.dtype))
    T = lead[-1]
    norms = np.linalg.norm(obj.r6.reshape(lead + (2, 3)), axis=-1)   # (..., 2) column norms
    if (norms < 1e-6).any():
        raise RecordError(f"{owner}.r6: a 6-D rotation column has zero length; it cannot be orthonormalised")
    goal = getattr(obj, "goal_frame", None)
    if goal is not None and goal.size and (goal.min() < 0 or goal.max() >= T):
        raise RecordError(f"{owner}.goal_frame: values must lie in [0, {T})")
    index = getattr(obj, "frame_index", None)
    if index is not None and index.size and (index.min() < 0 or index.max() > _MAX_FRAME_INDEX):
        raise RecordError(f"{owner}.frame_index: values must lie in [0, {_MAX_FRAME_INDEX}]")
    fps = float(obj.fps)
    if not (np.isfinite(fps) and fps > 0):
        raise RecordError(f"{owner}.fps: must be a positive number of frames per second, got {obj.fps}")
    set_("fps", fps)
    if obj.kind not in MOTION_KINDS:
        raise RecordError(f"{owner}.kind: {obj.kind!r} is not one of {MOTION_KINDS}")


@dataclass(frozen=True, eq=False)
class ProceduralLabels:
    """Ground truth of a procedural motion that the dataset does not store."""

    contact: np.ndarray                 # (T, 4) bool planned anchors: left foot, right foot, gluteus, back
    knee: np.ndarray                    # (T, 2) rad knee flexion (left, right)
    segments: tuple = ()                # ((name, first frame, frame count), ...) in frame order
    scene_id: str = ""
    seed: int = 0

    def check(self, T: int) -> "ProceduralLabels":
        """These labels validated for a T-frame record (RecordError naming the field)."""
        contact = np.asarray(self.contact)
        if contact.shape != (T, 4) or contact.dtype != bool:
            raise RecordError(f"ProceduralLabels.contact: expected bool shape {(T, 4)}, got {contact.dtype} "
                              f"{contact.shape}")
        knee = _field("ProceduralLabels", "knee", self.knee, (T, 2), np.float64)
        segments = tuple((str(n), int(a), int(k)) for n, a, k in self.segments)
        for n, a, k in segments:
            if a < 0 or k < 0 or a + k > T:
                raise RecordError(f"ProceduralLabels.segments: {n!r} spans frames [{a}, {a + k}) outside [0, {T})")
        return ProceduralLabels(contact, knee, segments, str(self.scene_id), int(self.seed))

    def cut(self, start: int, stop: int) -> "ProceduralLabels":
        """Labels of frames ``start:stop`` (segments clipped to them, renumbered from 0)."""
        segments = tuple((n, max(a, start) - start, min(a + k, stop) - max(a, start))
                         for n, a, k in self.segments if a < stop and a + k > start)
        return ProceduralLabels(self.contact[start:stop], self.knee[start:stop], segments, self.scene_id, self.seed)


@dataclass(frozen=True, eq=False)
class MotionRecord:
    """T frames of one SMPL-X body (see the module docstring for every field)."""

    t: np.ndarray                       # (T, 3) world pelvis position, m
    r6: np.ndarray                      # (T, 6) world root orientation, 6-D
    betas: np.ndarray                   # (10,) β
    body_pose: np.ndarray               # (T, 21, 3) axis-angle, rad
    hand_pca: np.ndarray                # (T, 2, 12) θh [left, right]
    state: np.ndarray                   # (T,) int8 AnchorState (-1 invalid)
    phase: np.ndarray                   # (T,) locomotion phase in [0, 1)
    omega: np.ndarray                   # (T,) ω, phase step per frame
    body_latent: Optional[np.ndarray] = None   # (T, 32) θp
    goal_frame: Optional[np.ndarray] = None    # (T,) int64 goal frame of each frame; None = next rest
    fps: float = FPS
    kind: str = "mixed"                 # one of MOTION_KINDS
    labels: Optional[ProceduralLabels] = None
    hand_pose: Optional[np.ndarray] = None     # (T, 2, 15, 3) θh decoded, axis-angle, rad
    joints: Optional[np.ndarray] = None        # (T, 55, 3) world joint positions, m
    frame_index: Optional[np.ndarray] = None   # (T,) index in the synthesised sequence; None = 0..T-1

    def __post_init__(self) -> None:
        t = np.asarray(self.t)
        if t.ndim != 2:
            raise RecordError(f"MotionRecord.t: expected shape (T, 3), got {t.shape}")
        T = t.shape[0]
        _validate_frames(self, "MotionRecord", (T,))
        object.__setattr__(self, "betas", _field("MotionRecord", "betas", self.betas, (NUM_BETAS,), np.float32))
        if self.labels is not None:
            object.__setattr__(self, "labels", self.labels.check(T))

    def __len__(self) -> int:
        return self.t.shape[0]

    def root_matrix(self) -> np.ndarray:
        """(T, 3, 3) float64 world root orientation R (from r6, orthonormalised)."""
        return rotations.rot6d_to_matrix(self.r6.astype(np.float64))

    def frame_indices(self) -> np.ndarray:
        """(T,) int64 ``frame_index``, or 0..T-1 when the record has none."""
        return np.arange(len(self), dtype=np.int64) if self.frame_index is None else self.frame_index

    def goals(self) -> np.ndarray:
        """(T,) int64 goal frame of every frame.

        ``goal_frame`` when given, else the arrival at the next rest
        (:func:`rest_goal_frames`); a goal on an
        invalid frame falls back to the last valid frame before it
        (:func:`valid_goal_frames`).
        """
        goal = self.goal_frame if self.goal_frame is not None else rest_goal_frames(self.t, self.state, self.fps)
        return valid_goal_frames(goal, self.state)

    def cut(self, start: int, stop: Optional[int] = None) -> "MotionRecord":
        """Frames ``start:stop`` as a record (goal frames clipped into them)."""
        start, stop, _ = slice(start, stop).indices(len(self))
        stop = max(start, stop)
        kw = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in FRAME_FIELDS and v is not None:
                v = v[start:stop]
            kw[f.name] = v
        if self.goal_frame is not None:
            kw["goal_frame"] = np.clip(self.goal_frame[start:stop] - start, 0, max(stop - start - 1, 0))
        if self.labels is not None:
            kw["labels"] = self.labels.cut(start, stop)
        return MotionRecord(**kw)


@dataclass(frozen=True, eq=False)
class RecordBatch:
    """B records of T frames each, stacked along a leading batch axis (what the networks consume).

    Fields as :class:`MotionRecord` with shapes ``(B, T, ...)`` and
    ``betas (B, 10)``; one ``fps`` and ``kind`` for the batch.
    """

    t: np.ndarray                       # (B, T, 3)
    r6: np.ndarray                      # (B, T, 6)
    betas: np.ndarray                   # (B, 10)
    body_pose: np.ndarray               # (B, T, 21, 3)
    hand_pca: np.ndarray                # (B, T, 2, 12)
    state: np.ndarray                   # (B, T) int8
    phase: np.ndarray                   # (B, T) in [0, 1)
    omega: np.ndarray                   # (B, T)
    body_latent: Optional[np.ndarray] = None   # (B, T, 32)
    fps: float = FPS
    kind: str = "mixed"

    def __post_init__(self) -> None:
        t = np.asarray(self.t)
        if t.ndim != 3:
            raise RecordError(f"RecordBatch.t: expected shape (B, T, 3), got {t.shape}")
        B, T = t.shape[:2]
        _validate_frames(self, "RecordBatch", (B, T))
        object.__setattr__(self, "betas", _field("RecordBatch", "betas", self.betas, (B, NUM_BETAS), np.float32))

    def __len__(self) -> int:
        return self.t.shape[0]

    @classmethod
    def stack(cls, records: Sequence[MotionRecord]) -> "RecordBatch":
        """Stack records of equal length and frame rate (latents kept when every record has them)."""
        if not records:
            raise RecordError("RecordBatch.stack: no records given")
        lengths = {len(r) for r in records}
        rates = {r.fps for r in records}
        if len(lengths) > 1 or len(rates) > 1:
            raise RecordError(f"RecordBatch.stack: records differ in length {sorted(lengths)} or fps {sorted(rates)}")
        kinds = {r.kind for r in records}
        latent = None
        if all(r.body_latent is not None for r in records):
            latent = np.stack([r.body_latent for r in records])
        return cls(**{k: np.stack([getattr(r, k) for r in records])
                      for k in ("t", "r6", "betas", "body_pose", "hand_pca", "state", "phase", "omega")},
                   body_latent=latent, fps=records[0].fps, kind=kinds.pop() if len(kinds) == 1 else "mixed")

    def __getitem__(self, b: int) -> MotionRecord:
        """Record ``b`` of the batch."""
        return MotionRecord(t=self.t[b], r6=self.r6[b], betas=self.betas[b], body_pose=self.body_pose[b],
                            hand_pca=self.hand_pca[b], state=self.state[b], phase=self.phase[b],
                            omega=self.omega[b], body_latent=None if self.body_latent is None else self.body_latent[b],
                            fps=self.fps, kind=self.kind)


@dataclass(frozen=True, eq=False)
class Motion:
    """A motion of one body with the goal it aims at (``msg/Motion.msg``); the frame rate is ``frames.fps``."""

    frames: MotionRecord
    goal_t: np.ndarray                  # (3,) goal pelvis position t_G, m
    goal_r6: np.ndarray                 # (6,) goal orientation r_G, 6-D
    goal_state: int = AnchorState.IDLE  # a trainable state (the message has no INVALID)
    kind: int = MotionKind.LATENT

    def __post_init__(self) -> None:
        if not isinstance(self.frames, MotionRecord):
            raise RecordError(f"Motion.frames: expected a MotionRecord, got {type(self.frames).__name__}")
        object.__setattr__(self, "goal_t", _field("Motion", "goal_t", self.goal_t, (3,), np.float32))
        object.__setattr__(self, "goal_r6", _field("Motion", "goal_r6", self.goal_r6, (ROT6D_DIM,), np.float32))
        if int(self.goal_state) not in range(NUM_STATES):
            raise RecordError(f"Motion.goal_state: {self.goal_state} is not a trainable AnchorState "
                              f"{[f'{a.name}={a.value}' for a in AnchorState if a >= 0]}")
        if int(self.kind) not in {k.value for k in MotionKind}:
            raise RecordError(f"Motion.kind: {self.kind} is not a MotionKind")

    @property
    def frame_rate(self) -> float:
        """Frames per second (Hz) of the motion."""
        return self.frames.fps
