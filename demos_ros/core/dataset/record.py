"""One generated motion as arrays (what a motion generator hands to the dataset).

A :class:`MotionRecord` is T frames at the dataset frame rate of one body in
one scene, in the world frame (metres, z up).  It is the unit the writer
stores; :func:`demos_ros.core.dataset.windows.window_starts` cuts samples out
of it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from demos_ros.core.dataset.format import MOTION_KINDS, DatasetFormatError


def _arr(name: str, value, shape: tuple, dtype) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(value), dtype=dtype)
    if a.shape != shape:
        raise DatasetFormatError(f"motion record {name}: expected shape {shape}, got {a.shape}")
    if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
        raise DatasetFormatError(f"motion record {name}: contains NaN or inf")
    return a


@dataclass(frozen=True)
class MotionRecord:
    """T frames of one SMPL-X body (see ``format.py`` for every field's convention)."""

    t: np.ndarray              # (T, 3) world pelvis position, m
    r6: np.ndarray             # (T, 6) world root orientation, 6-D
    betas: np.ndarray          # (10,) body shape
    body_pose: np.ndarray      # (T, 21, 3) axis-angle, rad
    hand_pca: np.ndarray       # (T, 2, 12) theta_h [left, right]
    state: np.ndarray          # (T,) int8 AnchorState (-1 invalid)
    phase: np.ndarray          # (T,) locomotion phase in [0, 1)
    omega: np.ndarray          # (T,) phase step per frame
    kind: str = "mixed"        # one of MOTION_KINDS
    goal_frame: Optional[np.ndarray] = None   # (T,) int: frame holding each frame's goal; None = next rest
    body_latent: Optional[np.ndarray] = None  # (T, 32) theta_p, when a pose prior encoded it

    def __post_init__(self) -> None:
        t = np.asarray(self.t)
        if t.ndim != 2 or t.shape[1] != 3:
            raise DatasetFormatError(f"motion record t: expected shape (T, 3), got {t.shape}")
        T = t.shape[0]
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("t", _arr("t", t, (T, 3), np.float32))
        set_("r6", _arr("r6", self.r6, (T, 6), np.float32))
        set_("betas", _arr("betas", self.betas, (10,), np.float32))
        set_("body_pose", _arr("body_pose", self.body_pose, (T, 21, 3), np.float32))
        set_("hand_pca", _arr("hand_pca", self.hand_pca, (T, 2, 12), np.float32))
        set_("state", _arr("state", self.state, (T,), np.int8))
        set_("phase", _arr("phase", self.phase, (T,), np.float32))
        set_("omega", _arr("omega", self.omega, (T,), np.float32))
        if self.kind not in MOTION_KINDS:
            raise DatasetFormatError(f"motion record kind {self.kind!r} is not one of {MOTION_KINDS}")
        if self.goal_frame is not None:
            g = _arr("goal_frame", self.goal_frame, (T,), np.int64)
            if T and (g.min() < 0 or g.max() >= T):
                raise DatasetFormatError(f"motion record goal_frame: values must lie in [0, {T})")
            set_("goal_frame", g)
        if self.body_latent is not None:
            set_("body_latent", _arr("body_latent", self.body_latent, (T, 32), np.float32))
        if ((self.state < -1) | (self.state > 3)).any():
            raise DatasetFormatError("motion record state: values must be AnchorState codes -1..3")

    def __len__(self) -> int:
        return self.t.shape[0]

    def goals(self, fps: float = 30.0) -> np.ndarray:
        """(T,) int64 goal frame of every frame: ``goal_frame`` when given, else the
        arrival at the next rest (:func:`demos_ros.core.dataset.windows.rest_goal_frames`)."""
        if self.goal_frame is not None:
            return self.goal_frame
        from demos_ros.core.dataset.windows import rest_goal_frames

        return rest_goal_frames(self.t, self.state, fps)
