"""The latent motion S̈_T: K frames of a motion in the blending space of DEMOS (§3.4).

The space is the Cartesian product the paper blends in: pelvis translation t (Euclidean, m), root
orientation r in 6-D (the first two columns of R, :func:`demos_ros.core.rotations.rot6d_to_matrix`)
and the pose feature θp ⊕ θh (pose-prior latent ⊕ both hands' PCA).  The anchor-state
probabilities ŝ and the locomotion phase p̂ ride along: no-skating reads them at the execution
frame, and they are blended like the rest (:mod:`demos_ros.core.synthesis.blending`).

Everything is batch-first (B bodies, K = HORIZON frames) in the world frame (REP-103, z up).  Frame
0 is the *execution frame*: the frame the body shows at tick T; the synthesized motion is
``[S̈_0[0], S̈_1[0], …]``.

Arrays are stored as float64 without a copy when they already are float64: the functions of this
package never write into a LatentMotion's arrays and always return new ones; callers should not
write into them either.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from demos_ros.core.constants import NUM_STATES, ROT6D_DIM, START_POSE_DIM

__all__ = ["ExecutionFrame", "LatentError", "LatentMotion", "check_same_shape"]

#: Tolerance on sum(state_prob) = 1 (float32 network outputs sum to 1 within ~1e-6).
_PROB_SUM_TOL = 1e-3


class LatentError(ValueError):
    """A latent motion (or a pair of them) has the wrong shape or non-finite values; the message
    names the field, the shape it has and the one expected."""


@dataclass(frozen=True)
class ExecutionFrame:
    """Frame 0 of every body of a :class:`LatentMotion`: what the bodies show at this tick."""

    t: np.ndarray            # (B, 3) pelvis position, m
    r6: np.ndarray           # (B, 6) root orientation, 6-D
    pose: np.ndarray         # (B, 56) θp ⊕ θh
    state_prob: np.ndarray   # (B, 4) anchor-state probabilities ŝ
    phase: np.ndarray        # (B,) locomotion phase p̂ in [0, 1)

    @property
    def state(self) -> np.ndarray:
        """(B,) int64 predicted anchor state: argmax of ``state_prob`` (AnchorState values)."""
        return np.argmax(self.state_prob, axis=-1)


@dataclass(frozen=True)
class LatentMotion:
    """K frames of B bodies in the blending space; see the module docstring.

    Construction checks every shape against the others and against the constants
    (6-D rotation, 56 = θp ⊕ θh, 4 anchor states), that every value is finite, that the phase lies
    in [0, 1] and that each frame's state probabilities are >= 0 and sum to 1 (within 1e-3);
    it raises :class:`LatentError` otherwise.
    """

    t: np.ndarray            # (B, K, 3) pelvis translation t, m, world frame
    r6: np.ndarray           # (B, K, 6) root orientation r = [R[:, 0], R[:, 1]]
    pose: np.ndarray         # (B, K, 56) P = θp (32) ⊕ θh (24)
    state_prob: np.ndarray   # (B, K, 4) ŝ, AnchorState order (IDLE, LOCOMOTION, SITTING, LYING)
    phase: np.ndarray        # (B, K) p̂ in [0, 1): 0 = left heel strike, 0.5 = right heel strike

    def __post_init__(self) -> None:
        arrays = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            try:
                a = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise LatentError(f"LatentMotion.{f.name}: not a numeric array ({exc})") from None
            arrays[f.name] = a
            object.__setattr__(self, f.name, a)
        t = arrays["t"]
        if t.ndim != 3 or t.shape[-1] != 3:
            raise LatentError(f"LatentMotion.t: expected shape (B, K, 3), got {t.shape}; "
                              "add the batch axis for a single body (t[None])")
        B, K = t.shape[:2]
        if K < 1:
            raise LatentError(f"LatentMotion: K must be >= 1 frame, got t of shape {t.shape}")
        expected = {"r6": (B, K, ROT6D_DIM), "pose": (B, K, START_POSE_DIM),
                    "state_prob": (B, K, NUM_STATES), "phase": (B, K)}
        for name, shape in expected.items():
            if arrays[name].shape != shape:
                raise LatentError(f"LatentMotion.{name}: expected shape {shape} (B, K from t), "
                                  f"got {arrays[name].shape}")
        for name, a in arrays.items():
            if not np.isfinite(a).all():
                bad = np.argwhere(~np.isfinite(a))[0]
                raise LatentError(f"LatentMotion.{name}: non-finite value at index {tuple(bad)}; "
                                  "drop or reset that body before blending")
        phase = arrays["phase"]
        if phase.min() < 0.0 or phase.max() > 1.0:
            raise LatentError(f"LatentMotion.phase: expected values in [0, 1), got range "
                              f"[{phase.min():.4g}, {phase.max():.4g}]; wrap it with np.mod(phase, 1)")
        p = arrays["state_prob"]
        if p.min() < 0.0 or np.abs(p.sum(-1) - 1.0).max() > _PROB_SUM_TOL:
            raise LatentError("LatentMotion.state_prob: expected probabilities (>= 0, summing to 1 per "
                              f"frame), got min {p.min():.4g} and sums in [{p.sum(-1).min():.4g}, "
                              f"{p.sum(-1).max():.4g}]; pass softmax(logits), not the logits")

    @property
    def batch(self) -> int:
        """B, the number of bodies."""
        return self.t.shape[0]

    @property
    def horizon(self) -> int:
        """K, the number of frames."""
        return self.t.shape[1]

    def execution_frame(self) -> ExecutionFrame:
        """Frame 0 of each body (views, no copy)."""
        return ExecutionFrame(self.t[:, 0], self.r6[:, 0], self.pose[:, 0], self.state_prob[:, 0],
                              self.phase[:, 0])

    def shifted(self, n: int = 1) -> "LatentMotion":
        """The motion advanced by ``n`` frames: frame τ of the result is frame τ + n of this one, and
        the last ``n`` frames repeat the last frame (a valid motion standing in for the paper's zero
        placeholder R̈_{T-1}[k], whose blend weight is 0 anyway).

        Use it when a tick executed ``n + 1`` frames: ``blend(previous.shifted(n), hypothesis)``
        then aligns frame τ + 1 of the shifted buffer with frame τ of the hypothesis.
        """
        if not 0 <= n:
            raise LatentError(f"LatentMotion.shifted: n must be >= 0, got {n}")
        K = self.horizon
        idx = np.minimum(np.arange(K) + n, K - 1)                     # (K,) source frame of each frame
        return LatentMotion(self.t[:, idx], self.r6[:, idx], self.pose[:, idx],
                            self.state_prob[:, idx], self.phase[:, idx])

    def select(self, keep: np.ndarray, other: "LatentMotion") -> "LatentMotion":
        """Per body: this motion where ``keep`` (B,) is True, ``other`` elsewhere (same B and K)."""
        check_same_shape(self, other, "LatentMotion.select")
        keep = np.asarray(keep, dtype=bool)
        if keep.shape != (self.batch,):
            raise LatentError(f"LatentMotion.select: keep must have shape ({self.batch},), got {keep.shape}")
        k3 = keep[:, None, None]                                      # (B, 1, 1)
        return LatentMotion(np.where(k3, self.t, other.t), np.where(k3, self.r6, other.r6),
                            np.where(k3, self.pose, other.pose),
                            np.where(k3, self.state_prob, other.state_prob),
                            np.where(keep[:, None], self.phase, other.phase))


def check_same_shape(a: LatentMotion, b: LatentMotion, where: str) -> None:
    """Raise :class:`LatentError` unless ``a`` and ``b`` have the same B and K."""
    if a.t.shape != b.t.shape:
        raise LatentError(f"{where}: the motions differ in (B, K): {a.t.shape[:2]} vs {b.t.shape[:2]}; "
                          "blend buffers of the same bodies and horizon")
