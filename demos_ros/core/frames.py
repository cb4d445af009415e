"""SMPL-X body frames and motions as arrays: what the synthesis produces.

A :class:`BodyFrames` holds T frames of one body (T = 1 for a single instant,
T = k = 60 for the latent motion buffer S̈_T or a hypothesised motion Ŝ_T) in
the REP-103 world frame (metres, z up; body frame x forward, y left, z up).
It mirrors ``msg/BodyFrame.msg`` field by field; ``demos_ros.ros.body_msgs``
converts between the two.  Construction validates shapes and finiteness and
raises :class:`BodyFrameError` naming the field, so a bad frame never reaches
a publisher.

Shape vocabulary: T frames, J joints (55 SMPL-X joints).
"""
from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Optional

import numpy as np

NUM_BETAS = 10          # β ∈ R^10
BODY_LATENT_DIM = 32    # θp ∈ R^32 (VPoser-style latent)
NUM_BODY_JOINTS = 21    # SMPL-X body joints 1..21 (axis-angle decoded θp)
NUM_HAND_PCA = 12       # per hand; θh ∈ R^24 for both hands
NUM_HAND_JOINTS = 15    # per hand
NUM_JOINTS = 55         # all SMPL-X joints (positions)


class FrameState(enum.IntEnum):
    """Anchor states as carried in messages (``BodyFrame.STATE_*``)."""

    IDLE = 0
    LOCOMOTION = 1
    SITTING = 2
    LYING = 3


class MotionKind(enum.IntEnum):
    """What a motion is (``Motion.KIND_*``)."""

    LATENT = 0       # latent motion S̈_T; frame 0 is the execution frame
    HYPOTHESIS = 1   # hypothesised motion Ŝ_T
    RECORDED = 2     # ground truth or recorded motion


class BodyFrameError(ValueError):
    """A body frame or motion has a wrong shape, a non-finite value or a bad state."""


def _field(name: str, value, shape: tuple[int, ...], dtype=np.float32) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != shape:
        raise BodyFrameError(f"{name}: expected shape {shape}, got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=dtype)
    if np.issubdtype(arr.dtype, np.floating) and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise BodyFrameError(f"{name}: non-finite value at index {bad}; every field must be finite")
    return arr


@dataclass(frozen=True)
class BodyFrames:
    """T frames of one SMPL-X body (see ``msg/BodyFrame.msg`` for conventions).

    Arrays are converted to contiguous float32 (indices to integers) and
    checked on construction.
    """

    t: np.ndarray                    # (T, 3) world position of the pelvis joint, m
    r6: np.ndarray                   # (T, 6) world root orientation, 6-D (first two columns of R)
    betas: np.ndarray                # (10,) β, shared by all frames
    body_latent: np.ndarray          # (T, 32) θp, pose-prior latent
    body_pose: np.ndarray            # (T, 21, 3) θp decoded, axis-angle, rad
    hand_pca: np.ndarray             # (T, 2, 12) θh, [left, right] PCA coefficients
    hand_pose: np.ndarray            # (T, 2, 15, 3) θh decoded, axis-angle, rad
    state: np.ndarray                # (T,) FrameState values
    phase: np.ndarray                # (T,) locomotion phase in [0, 1)
    phase_step: np.ndarray           # (T,) ω, phase advance per frame
    frame_index: np.ndarray          # (T,) index in the synthesised sequence
    joints: Optional[np.ndarray] = None  # (T, 55, 3) world joint positions, m, or None

    def __post_init__(self) -> None:
        t = np.asarray(self.t)
        if t.ndim != 2:
            raise BodyFrameError(f"t: expected shape (T, 3), got {t.shape}")
        T = t.shape[0]
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("t", _field("t", t, (T, 3)))
        set_("r6", _field("r6", self.r6, (T, 6)))
        set_("betas", _field("betas", self.betas, (NUM_BETAS,)))
        set_("body_latent", _field("body_latent", self.body_latent, (T, BODY_LATENT_DIM)))
        set_("body_pose", _field("body_pose", self.body_pose, (T, NUM_BODY_JOINTS, 3)))
        set_("hand_pca", _field("hand_pca", self.hand_pca, (T, 2, NUM_HAND_PCA)))
        set_("hand_pose", _field("hand_pose", self.hand_pose, (T, 2, NUM_HAND_JOINTS, 3)))
        set_("phase", _field("phase", self.phase, (T,)))
        set_("phase_step", _field("phase_step", self.phase_step, (T,)))
        state = _field("state", self.state, (T,), dtype=np.int64)
        valid = np.isin(state, [s.value for s in FrameState])
        if not valid.all():
            raise BodyFrameError(
                f"state: value {int(state[~valid][0])} at frame {int(np.argmin(valid))} is not one of "
                f"{[f'{s.name}={s.value}' for s in FrameState]}"
            )
        set_("state", state.astype(np.uint8))
        index = _field("frame_index", self.frame_index, (T,), dtype=np.int64)
        if (index < 0).any():
            raise BodyFrameError("frame_index: must be >= 0")
        set_("frame_index", index)
        if self.joints is not None:
            set_("joints", _field("joints", self.joints, (T, NUM_JOINTS, 3)))
        norms = np.linalg.norm(self.r6.reshape(T, 2, 3), axis=-1)  # (T, 2) column norms
        if (norms < 1e-6).any():
            raise BodyFrameError("r6: a 6-D rotation column has zero length; it cannot be orthonormalised")

    def __len__(self) -> int:
        return self.t.shape[0]

    def slice(self, index: slice | int) -> "BodyFrames":
        """Frames ``index`` (an int gives a T = 1 sequence)."""
        if isinstance(index, int):
            index = slice(index, index + 1 if index != -1 else None)
        kw = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kw[f.name] = value if f.name == "betas" or value is None else value[index]
        return BodyFrames(**kw)

    @classmethod
    def rest(cls, T: int = 1, betas: Optional[np.ndarray] = None, pelvis_height: float = 0.0) -> "BodyFrames":
        """T frames of a body at rest (identity orientation) with its pelvis at the given height."""
        eye6 = np.array([1, 0, 0, 0, 1, 0], np.float32)
        t = np.zeros((T, 3), np.float32)
        t[:, 2] = pelvis_height
        return cls(
            t=t,
            r6=np.tile(eye6, (T, 1)),
            betas=np.zeros(NUM_BETAS, np.float32) if betas is None else betas,
            body_latent=np.zeros((T, BODY_LATENT_DIM), np.float32),
            body_pose=np.zeros((T, NUM_BODY_JOINTS, 3), np.float32),
            hand_pca=np.zeros((T, 2, NUM_HAND_PCA), np.float32),
            hand_pose=np.zeros((T, 2, NUM_HAND_JOINTS, 3), np.float32),
            state=np.full(T, FrameState.IDLE, np.uint8),
            phase=np.zeros(T, np.float32),
            phase_step=np.zeros(T, np.float32),
            frame_index=np.arange(T),
        )


@dataclass(frozen=True)
class Motion:
    """A motion of one body with the goal it aims at (``msg/Motion.msg``)."""

    frames: BodyFrames
    goal_t: np.ndarray               # (3,) goal pelvis position t_G, m
    goal_r6: np.ndarray              # (6,) goal orientation r_G, 6-D
    goal_state: int = FrameState.IDLE
    kind: int = MotionKind.LATENT
    frame_rate: float = 30.0         # Hz

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal_t", _field("goal_t", self.goal_t, (3,)))
        object.__setattr__(self, "goal_r6", _field("goal_r6", self.goal_r6, (6,)))
        if int(self.goal_state) not in {s.value for s in FrameState}:
            raise BodyFrameError(f"goal_state: {self.goal_state} is not a FrameState")
        if int(self.kind) not in {k.value for k in MotionKind}:
            raise BodyFrameError(f"kind: {self.kind} is not a MotionKind")
        if not (np.isfinite(self.frame_rate) and self.frame_rate > 0):
            raise BodyFrameError(f"frame_rate: must be a positive number of Hz, got {self.frame_rate}")
