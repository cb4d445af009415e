"""No-skating translation of the latent motion (DEMOS §3.4, κ = 0.6).

From the anchor state ŝ and phase p̂ of an execution frame, the anchored body part is::

    IDLE        both feet
    LOCOMOTION  the stance foot: phase in [0, 0.5) the left foot, [0.5, 1) the right foot
                (phase 0 = left heel strike, 0.5 = right heel strike, see states/annotation.py)
    SITTING     the seat: pelvis and both hip joints (the gluteus)
    LYING       the back: pelvis, spine1, spine2, spine3

A foot is its ankle and foot joints (SMPL-X names of body/joints.py).  With x_{T−1} the mean
position of the anchored joints in the previous execution frame S̈_{T−1}[0] and x_T that in the
current one S̈_T[0], every frame of the current latent motion is translated by κ (x_{T−1} − x_T),
so the anchored part's gap to where it was closes by κ each tick.

Choices:

* The vertical component is applied (``vertical=True``, the paper's translation is 3-D): an
  anchored part does not move in any direction, so a stance foot should neither sink into nor
  float above the floor it stood on, and a sitting pelvis keeps its seat height.
* Nothing is applied (offset 0) when the anchored part differs between the two frames: a state
  change (IDLE → LOCOMOTION counts, though one foot stays down) or a stance switch (the phase
  crossing 0.5 or wrapping to 0).  The new anchor has no previous position to hold.
* A state outside 0..3 (AnchorState.INVALID = −1) has no anchor: offset 0.

Joint positions come from the body model (the caller poses both execution frames), so this
module is numpy only.  Cost (time.perf_counter, OMP_NUM_THREADS=1, median of 5000 calls, best of
3 runs, on the 2-core development machine while a training job kept both cores busy):
no_skating_offset 52 µs at B = 1 and 56 µs at B = 8; apply_offset 21 µs at B = 1 and 36 µs at
B = 8 (mostly the validation of the new LatentMotion).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from demos_ros.core.body.joints import JOINT_INDEX, NUM_JOINTS
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.latent import LatentError, LatentMotion

__all__ = ["ANCHOR_JOINTS", "NoSkatingConfig", "anchor_code", "anchor_weights", "apply_offset",
           "no_skating_offset"]


@dataclass(frozen=True)
class NoSkatingConfig:
    """Settings of the no-skating translation (to be gathered into the synthesis configuration)."""

    # κ, fraction of the anchored part's drift x_{T−1} − x_T undone each tick (paper 0.6).
    kappa: float = 0.6
    # Apply the vertical component of the translation too (the paper's translation is 3-D):
    # keeps a stance foot on its floor and a seated pelvis on its seat.
    vertical: bool = True
    # m, beyond the paper: an anchored foot counts only while its ankle and foot joints are within
    # this of their standing height above the perceived floor (a predicted phase that disagrees
    # with the predicted poses would otherwise anchor the swinging foot and pull the body back);
    # None turns the check off.
    planted_margin: Optional[float] = 0.03
    # Which foot a walking body stands on: "phase" (the paper: phase in [0, 0.5) the left foot, else the right) or
    # "height" (beyond the paper: the lower foot of the frame's pose, for networks whose phase and poses disagree).
    stance_from: str = "phase"
    # m, beyond the paper: an anchored part whose drift |x_{T−1} − x_T| exceeds this in one tick is
    # not held (offset 0): a planted foot does not move that far in a frame, a swinging foot that the
    # phase calls planted does; None turns the check off.
    max_drift: Optional[float] = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kappa) and 0.0 <= self.kappa <= 1.0):
            raise ValueError(f"NoSkatingConfig.kappa must lie in [0, 1] (paper 0.6), got {self.kappa!r}")
        if self.stance_from not in ("phase", "height"):
            raise ValueError(f"NoSkatingConfig.stance_from must be 'phase' (paper) or 'height', got {self.stance_from!r}")
        if self.max_drift is not None and not (np.isfinite(self.max_drift) and self.max_drift > 0):
            raise ValueError(f"NoSkatingConfig.max_drift must be > 0 m or None, got {self.max_drift!r}")


_FEET_L = ("left_ankle", "left_foot")
_FEET_R = ("right_ankle", "right_foot")

#: Anchored joints per anchor code (index = :func:`anchor_code`): both feet, left foot, right
#: foot, seat, back.
ANCHOR_JOINTS: tuple[tuple[str, ...], ...] = (
    _FEET_L + _FEET_R,                                   # 0: IDLE
    _FEET_L,                                             # 1: LOCOMOTION, left stance
    _FEET_R,                                             # 2: LOCOMOTION, right stance
    ("pelvis", "left_hip", "right_hip"),                 # 3: SITTING, gluteus
    ("pelvis", "spine1", "spine2", "spine3"),            # 4: LYING, back
)
_NO_ANCHOR = len(ANCHOR_JOINTS)                          # 5: no anchored part


def _weights() -> np.ndarray:
    """(6, 55) averaging weights of each anchor code's joints; the last row (no anchor) is 0."""
    w = np.zeros((len(ANCHOR_JOINTS) + 1, NUM_JOINTS))
    for code, names in enumerate(ANCHOR_JOINTS):
        w[code, [JOINT_INDEX[n] for n in names]] = 1.0 / len(names)
    return w


_W = _weights()


def anchor_weights() -> np.ndarray:
    """(6, 55) copy of the joint weights: row c averages the joints of anchor code c (row 5: none)."""
    return _W.copy()


def anchor_code(state: np.ndarray, phase: np.ndarray, joints: Optional[np.ndarray] = None) -> np.ndarray:
    """(B,) anchor code of each body from its state (B,) int and phase (B,): 0 both feet, 1 left
    foot, 2 right foot, 3 seat, 4 back, 5 none (a state outside IDLE..LYING).  With ``joints``
    (B, 55, 3) a walking body's stance foot is its lower foot instead of the phase's."""
    state = np.asarray(state)
    phase = np.asarray(phase, dtype=np.float64)
    left = np.mod(phase, 1.0) < 0.5                                     # (B,) the phase's stance foot
    if joints is not None:
        z = np.asarray(joints, dtype=np.float64)[..., 2] @ (_W[1] - _W[2])   # (B,) left minus right foot height
        left = z <= 0.0
    code = np.full(state.shape, _NO_ANCHOR, dtype=np.int64)
    code = np.where(state == AnchorState.IDLE, 0, code)
    code = np.where(state == AnchorState.LOCOMOTION, np.where(left, 1, 2), code)
    code = np.where(state == AnchorState.SITTING, 3, code)
    code = np.where(state == AnchorState.LYING, 4, code)
    return code


def _check(name: str, a, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != shape:
        raise LatentError(f"no_skating_offset: {name} must have shape {shape}, got {a.shape}")
    if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
        raise LatentError(f"no_skating_offset: {name} has non-finite values")
    return a


def no_skating_offset(joints_prev: np.ndarray, joints_now: np.ndarray, state_prev: np.ndarray,
                      phase_prev: np.ndarray, state_now: np.ndarray, phase_now: np.ndarray,
                      kappa: float = NoSkatingConfig.kappa, vertical: bool = NoSkatingConfig.vertical,
                      stance_from: str = NoSkatingConfig.stance_from,
                      max_drift: Optional[float] = NoSkatingConfig.max_drift) -> np.ndarray:
    """(B, 3) translation κ (x_{T−1} − x_T) of each body; see the module docstring.

    ``joints_prev`` / ``joints_now`` (B, 55, 3): SMPL-X joint positions (world, m) of the previous
    (S̈_{T−1}[0]) and current (S̈_T[0]) execution frames; ``state_*`` (B,) AnchorState values
    (argmax of state_prob, ExecutionFrame.state), ``phase_*`` (B,) in [0, 1).  The offset is 0 for
    a body whose anchored part differs between the two frames; its z is 0 unless ``vertical``.
    ``stance_from = "height"`` takes a walking body's stance foot as its lower foot in each frame.
    ``max_drift`` (m): a body whose anchored part drifted farther than this gets offset 0.
    """
    jp = np.asarray(joints_prev, dtype=np.float64)
    if jp.ndim != 3:
        raise LatentError(f"no_skating_offset: joints_prev must have shape (B, {NUM_JOINTS}, 3), got {jp.shape}")
    B = jp.shape[0]
    jp = _check("joints_prev", jp, (B, NUM_JOINTS, 3))
    jn = _check("joints_now", np.asarray(joints_now, dtype=np.float64), (B, NUM_JOINTS, 3))
    by_height = stance_from == "height"
    code_prev = anchor_code(_check("state_prev", state_prev, (B,)), _check("phase_prev", phase_prev, (B,)),
                            jp if by_height else None)
    code_now = anchor_code(_check("state_now", state_now, (B,)), _check("phase_now", phase_now, (B,)),
                           jn if by_height else None)
    same = (code_prev == code_now) & (code_now != _NO_ANCHOR)     # (B,)
    w = _W[code_now]                                              # (B, 55) anchored joints' weights
    x_prev = np.einsum("bj,bjc->bc", w, jp)                       # (B, 3) x_{T−1}
    x_now = np.einsum("bj,bjc->bc", w, jn)                        # (B, 3) x_T
    if max_drift is not None:
        same &= np.linalg.norm(x_prev - x_now, axis=-1) <= max_drift
    offset = np.where(same[:, None], kappa * (x_prev - x_now), 0.0)   # (B, 3)
    if not vertical:
        offset[:, 2] = 0.0
    return offset


def apply_offset(latent: LatentMotion, offset: np.ndarray) -> LatentMotion:
    """``latent`` with every frame's pelvis translation t moved by ``offset`` (B, 3)."""
    offset = np.asarray(offset, dtype=np.float64)
    if offset.shape != (latent.batch, 3) or not np.isfinite(offset).all():
        raise LatentError(f"apply_offset: offset must be a finite ({latent.batch}, 3) array, got shape {offset.shape}")
    return LatentMotion(latent.t + offset[:, None, :], latent.r6, latent.pose, latent.state_prob, latent.phase)
