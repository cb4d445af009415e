"""Fréchet distance between two sets of motion features (paper Table 4).

The Fréchet distance between Gaussians N(μ1, Σ1) and N(μ2, Σ2) fitted to two
feature sets (rows = motions) is

    FD = |μ1 - μ2|² + tr(Σ1 + Σ2 - 2 (Σ1^½ Σ2 Σ1^½)^½)

(the square root of Σ1 Σ2 is taken through the symmetric positive
semi-definite Σ1^½ Σ2 Σ1^½, which has the same trace of its square root and
is computed by eigen-decomposition; tiny negative eigenvalues of rounding are
clipped).  Identical sets give 0; equal covariances and means shifted by d
give |d|².

Features of one K-frame window (``K = 60``), both rows of one set computed
the same way:

* :func:`motion_features` — the route and pose parameters: the pelvis
  translation relative to the window's start and the 6-D root orientation,
  both in the heading frame of the start body (so a motion is the same
  wherever and whichever way it starts), and the pose parameters (θp),
  taken every ``frame_stride`` frames and flattened.
* :func:`kinetic_features` — per joint, the mean horizontal and vertical
  kinetic energy per unit mass (½ v², from frame-to-frame velocities) and the
  mean acceleration magnitude (second differences), in the style of the
  kinetic features of AIST++ / Bailando.

Before the distance the features of both sets are standardised with the mean
and standard deviation of the reference (ground-truth) set
(:func:`standardise`), so that metres, radians and latent units weigh alike
and the value does not depend on units.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.constants import FPS, ROT6D_DIM
from demos_ros.core.eval.checks import EvalInputError, as_array

__all__ = ["gaussian_stats", "frechet_distance", "frechet_distance_sets", "standardise", "motion_features",
           "kinetic_features", "sqrtm_psd"]


def sqrtm_psd(S: np.ndarray) -> np.ndarray:
    """Symmetric square root of a symmetric positive semi-definite matrix (D, D)."""
    w, U = np.linalg.eigh((S + S.T) / 2)
    return (U * np.sqrt(np.clip(w, 0.0, None))) @ U.T


def gaussian_stats(features) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and covariance (D, D) of features (N, D), N >= 2 (unbiased covariance)."""
    X = as_array("gaussian_stats: features", features, 2)
    if X.shape[0] < 2:
        raise EvalInputError(f"gaussian_stats: need at least 2 feature rows, got {X.shape[0]}")
    return X.mean(axis=0), np.atleast_2d(np.cov(X, rowvar=False))


def frechet_distance(mu1, sigma1, mu2, sigma2) -> float:
    """Fréchet distance between N(mu1, sigma1) and N(mu2, sigma2) (means (D,), covariances (D, D))."""
    m1, m2 = np.asarray(mu1, np.float64).reshape(-1), np.asarray(mu2, np.float64).reshape(-1)
    S1, S2 = np.atleast_2d(np.asarray(sigma1, np.float64)), np.atleast_2d(np.asarray(sigma2, np.float64))
    D = len(m1)
    if m2.shape != (D,) or S1.shape != (D, D) or S2.shape != (D, D):
        raise EvalInputError(f"frechet_distance: means {m1.shape}, {m2.shape} and covariances {S1.shape}, "
                             f"{S2.shape} must be (D,) and (D, D) with one D")
    A = sqrtm_psd(S1)                                                  # Σ1^½
    M = A @ S2 @ A                                                     # Σ1^½ Σ2 Σ1^½, symmetric PSD
    tr_sqrt = np.sqrt(np.clip(np.linalg.eigvalsh((M + M.T) / 2), 0.0, None)).sum()
    fd = float(np.sum((m1 - m2) ** 2) + np.trace(S1) + np.trace(S2) - 2.0 * tr_sqrt)
    return max(fd, 0.0)


def standardise(reference, *others, min_std: float = 1e-6) -> list[np.ndarray]:
    """``reference (N, D)`` and every other (M, D) set scaled by the reference's mean and
    std per feature (features whose std is below ``min_std`` are only centred)."""
    R = as_array("standardise: reference", reference, 2)
    mu, sd = R.mean(axis=0), R.std(axis=0)
    sd = np.where(sd < min_std, 1.0, sd)
    out = [(R - mu) / sd]
    for k, X in enumerate(others):
        X = as_array(f"standardise: set {k + 1}", X, 2)
        if X.shape[1] != R.shape[1]:
            raise EvalInputError(f"standardise: set {k + 1} has {X.shape[1]} features, the reference {R.shape[1]}")
        out.append((X - mu) / sd)
    return out


def frechet_distance_sets(reference, other, min_std: float = 1e-6) -> float:
    """FD between feature sets ``reference (N, D)`` and ``other (M, D)`` after standardising
    both with the reference's statistics."""
    R, X = standardise(reference, other, min_std=min_std)
    return frechet_distance(*gaussian_stats(R), *gaussian_stats(X))


def motion_features(t, r6, pose, t0, r0, frame_stride: int = 10) -> np.ndarray:
    """(B, D) route + pose window features, D = ceil(K / stride) * (3 + 6 + P).

    ``t (B, K, 3)`` world pelvis and ``r6 (B, K, 6)`` root orientation of the
    window, ``pose (B, K, P)`` pose parameters (θp), ``t0 (B, 3)``, ``r0 (B, 6)``
    the body at the window's start (frame T), whose heading frame the route is
    expressed in.
    """
    t = as_array("motion_features: t", t, 3, (3,))
    B, K, _ = t.shape
    r6 = as_array("motion_features: r6", r6, 3, (ROT6D_DIM,))
    pose = as_array("motion_features: pose", pose, 3)
    t0 = as_array("motion_features: t0", t0, 2, (3,))
    r0 = as_array("motion_features: r0", r0, 2, (ROT6D_DIM,))
    if r6.shape[:2] != (B, K) or pose.shape[:2] != (B, K) or t0.shape[0] != B or r0.shape[0] != B:
        raise EvalInputError(f"motion_features: t {t.shape}, r6 {r6.shape}, pose {pose.shape}, t0 {t0.shape}, "
                             f"r0 {r0.shape} disagree on B or K")
    yaw = rotations.body_heading(rotations.rot6d_to_matrix(r0))        # (B,)
    H = rotations.matrix_from_yaw(yaw)                                 # (B, 3, 3) world_from_heading
    sel = slice(None, None, frame_stride)
    t_loc = np.einsum("bji,bkj->bki", H, t[:, sel] - t0[:, None])      # (B, K', 3) heading frame
    R_loc = np.einsum("bji,bkjl->bkil", H, rotations.rot6d_to_matrix(r6[:, sel]))   # (B, K', 3, 3)
    r_loc = rotations.matrix_to_rot6d(R_loc)                           # (B, K', 6)
    f = np.concatenate([t_loc, r_loc, pose[:, sel]], axis=-1)          # (B, K', 9 + P)
    return f.reshape(B, -1)                                            # (B, K' (9 + P))


def kinetic_features(joints, fps: float = FPS) -> np.ndarray:
    """(B, 3 J) kinetic features of joint windows ``joints (B, K, J, 3)`` (K >= 3): per joint,
    mean horizontal ½|v_xy|², mean vertical ½ v_z² (m²/s²) and mean |a| (m/s²)."""
    p = as_array("kinetic_features: joints", joints, 4, (None, 3))
    B, K, J, _ = p.shape
    if K < 3:
        raise EvalInputError(f"kinetic_features: need K >= 3 frames for accelerations, got {K}")
    v = np.diff(p, axis=1) * fps                                       # (B, K-1, J, 3) m/s
    a = np.diff(v, axis=1) * fps                                       # (B, K-2, J, 3) m/s²
    ke_h = 0.5 * (v[..., :2] ** 2).sum(-1).mean(axis=1)                # (B, J)
    ke_v = 0.5 * (v[..., 2] ** 2).mean(axis=1)                         # (B, J)
    acc = np.linalg.norm(a, axis=-1).mean(axis=1)                      # (B, J)
    return np.concatenate([ke_h, ke_v, acc], axis=1)                   # (B, 3 J)
