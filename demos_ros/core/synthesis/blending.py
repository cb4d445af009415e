"""Time-variant motion blending of the latent motion (DEMOS §3.4, Eq. "blending").

For each new hypothesis Ŝ_T the latent motion is updated frame by frame::

    S̈_T[τ] = (1 − α^ν) Ŝ_T[τ] + α^ν S̈_{T−1}[τ+1],   α = (k − τ − 1)/k,   τ = 0 … k−1

with ν = 4 and the placeholder S̈_{T−1}[k] = 0 (its weight α^ν is 0 at τ = k−1, so the last frame
is the hypothesis' whatever the placeholder).  The previous buffer is read one frame ahead because
one frame (its frame 0) was executed since T−1: this assumes exactly one executed frame per tick;
after n + 1 frames pass ``previous.shifted(n)``.  S̈_0 = Ŝ_0: with no previous motion the
hypothesis is returned.

Per component of :class:`~demos_ros.core.synthesis.latent.LatentMotion`:

* t, θp ⊕ θh: the equation as written;
* r6: the equation, then Gram–Schmidt (rotations.rot6d_to_matrix → matrix_to_rot6d) so that every
  blended frame is a rotation.  6-D has no double cover (unlike quaternions there is no sign to
  align first); the blend degenerates only for two orientations about 180° apart at about equal
  weights (blended columns nearly zero or parallel), and there the hypothesis' orientation is kept;
* state_prob: the equation, renormalised to sum 1;
* phase: blended on the unit circle, (cos 2πp, sin 2πp) with the same weights, the angle taken
  back into [0, 1), so 0.98 and 0.02 blend to about 0 rather than 0.5; where the blended vector
  nearly vanishes (opposite phases at equal weight) the hypothesis' phase is kept.

Cost (time.perf_counter, OMP_NUM_THREADS=1, K = 60, median of 2000 calls, best of 3 runs, on
the 2-core development machine while a training job kept both cores busy): 0.16 ms per call at
B = 1 and 0.35 ms at B = 8, the validation of the returned LatentMotion (0.02-0.03 ms) included.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from demos_ros.core.rotations import matrix_to_rot6d, rot6d_to_matrix
from demos_ros.core.synthesis.latent import LatentError, LatentMotion, check_same_shape

__all__ = ["BlendConfig", "blend", "blend_weights"]

#: Below this norm a blended direction (6-D column, phase vector) counts as degenerate.
_DEGENERATE = 1e-6


@dataclass(frozen=True)
class BlendConfig:
    """Settings of the latent motion blending (to be gathered into the synthesis configuration)."""

    # ν, exponent of the time-variant coefficient α = (k − τ − 1)/k; the weight of the previous
    # buffer is α^ν, so a larger ν hands over to the new hypothesis sooner (paper ν = 4).
    nu: float = 4.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.nu) and self.nu > 0):
            raise ValueError(f"BlendConfig.nu must be a positive number (paper 4), got {self.nu!r}")


def blend_weights(K: int, nu: float) -> np.ndarray:
    """(K,) weight α^ν of the previous buffer S̈_{T−1}[τ+1] at each frame τ, α = (K − τ − 1)/K.

    τ = 0 gives ((K − 1)/K)^ν (≈ 0.935 for K = 60, ν = 4), τ = K − 1 gives 0; the hypothesis'
    weight is 1 − α^ν.
    """
    if int(K) != K or K < 1:
        raise ValueError(f"blend_weights: K must be a positive integer, got {K!r}")
    if not (np.isfinite(nu) and nu > 0):
        raise ValueError(f"blend_weights: nu must be positive, got {nu!r}")
    tau = np.arange(K, dtype=np.float64)                          # (K,)
    alpha = (K - tau - 1.0) / K                                   # (K,) α
    return alpha ** nu


def blend(previous: Optional[LatentMotion], hypothesis: LatentMotion,
          cfg: BlendConfig = BlendConfig(), reset: Optional[np.ndarray] = None) -> LatentMotion:
    """S̈_T from S̈_{T−1} (``previous``) and Ŝ_T (``hypothesis``); see the module docstring.

    ``previous`` None returns ``hypothesis`` itself (S̈_0 = Ŝ_0).  ``reset`` (B,) bool marks
    bodies whose previous buffer is ignored (S̈_T = Ŝ_T for them: a body that just appeared,
    teleported or was re-planned).  Raises LatentError when the two motions differ in (B, K) or
    ``reset`` has the wrong shape.
    """
    if previous is None:
        return hypothesis
    check_same_shape(previous, hypothesis, "blend")
    B, K = hypothesis.batch, hypothesis.horizon
    w = np.broadcast_to(blend_weights(K, cfg.nu), (B, K))         # (B, K) α^ν
    if reset is not None:
        reset = np.asarray(reset, dtype=bool)
        if reset.shape != (B,):
            raise LatentError(f"blend: reset must be a (B,) = ({B},) bool mask, got shape {reset.shape}")
        w = np.where(reset[:, None], 0.0, w)                      # (B, K)
    w3 = w[..., None]                                             # (B, K, 1)

    def mix(prev: np.ndarray, hyp: np.ndarray, weight: np.ndarray) -> np.ndarray:
        """(1 − α^ν) hyp[τ] + α^ν prev[τ+1].  At τ = k−1 the weight is 0, so the placeholder
        prev[k] = 0 drops out and that frame is hyp[k−1]."""
        out = hyp.copy()                                          # (B, K, ...)
        wk = weight[:, :-1]                                       # (B, K−1, ...) τ = 0 … k−2
        out[:, :-1] += wk * (prev[:, 1:] - hyp[:, :-1])           # (1 − w) hyp + w prev[τ+1]
        return out

    t = mix(previous.t, hypothesis.t, w3)                         # (B, K, 3)
    pose = mix(previous.pose, hypothesis.pose, w3)                # (B, K, 56)

    r6 = mix(previous.r6, hypothesis.r6, w3)                      # (B, K, 6), not yet orthonormal
    a1, a2 = r6[..., :3], r6[..., 3:]
    n1 = np.linalg.norm(a1, axis=-1)                              # (B, K)
    n2 = np.linalg.norm(a2, axis=-1)                              # (B, K)
    dot = np.einsum("bki,bki->bk", a1, a2)                        # (B, K)
    area = np.sqrt(np.maximum((n1 * n2) ** 2 - dot ** 2, 0.0))    # (B, K) |a1 × a2| (Lagrange): 0 when parallel
    bad = (n1 < _DEGENERATE) | (area < _DEGENERATE * np.maximum(n1, _DEGENERATE))
    r6 = np.where(bad[..., None], hypothesis.r6, r6)
    r6 = matrix_to_rot6d(rot6d_to_matrix(r6))                     # (B, K, 6) Gram–Schmidt

    prob = mix(previous.state_prob, hypothesis.state_prob, w3)    # (B, K, 4)
    prob = prob / np.maximum(prob.sum(-1, keepdims=True), 1e-12)

    ang_prev = 2.0 * np.pi * previous.phase                       # (B, K)
    ang_hyp = 2.0 * np.pi * hypothesis.phase                      # (B, K)
    c = mix(np.cos(ang_prev), np.cos(ang_hyp), w)                 # (B, K)
    s = mix(np.sin(ang_prev), np.sin(ang_hyp), w)                 # (B, K)
    phase = np.mod(np.arctan2(s, c) / (2.0 * np.pi), 1.0)         # (B, K)
    phase = np.where(phase >= 1.0, 0.0, phase)                    # mod of a tiny negative rounds to 1
    phase = np.where(np.hypot(c, s) < _DEGENERATE, hypothesis.phase, phase)
    return LatentMotion(t, r6, pose, prob, phase)
