"""Upper body while walking: trunk counter-rotation, elbow swing, wrist swing.

Pure numpy over world joints ``(T, 55, 3)`` (SMPL-X order, z up) at ``fps``
frames per second; figures over the frames where the pelvis moves faster
than ``min_speed`` (m/s).  Shapes: T frames.

* **Axial rotation** of the pelvis (hip line) and of the shoulder line
  (shoulder joints): the yaw of the line's horizontal normal minus a
  reference heading, the pelvis facing low-passed over ``reference_s``
  seconds (longer than a stride, so the within-stride rotation is what is
  left).  People counter-rotate: the shoulder line turns against the
  pelvis (correlation < 0), 5-23 deg peak to peak.
* **Elbow angle**: the geometric angle between the shoulder->elbow and the
  elbow->wrist lines (0 = straight arm); its range over a stride (18-28 deg
  in motion capture).
* **Wrist fore-aft swing**: the wrist's position along the reference
  heading relative to the pelvis; its range over a stride (0.3-0.5 m at
  1-1.4 m/s).

Ranges "over a stride" are the median, over the moving frames, of the
max - min in a sliding window of ``window_s`` seconds (longer than the
slowest stride), averaged over left and right.
"""
from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import FPS
from demos_ros.core.eval.checks import EvalInputError, as_array
from demos_ros.core.eval.travel import PELVIS, facing_yaw, pelvis_velocity

__all__ = ["axial_rotations", "rotation_correlation", "elbow_angles", "wrist_fore_aft",
           "stride_range", "upper_body_figures"]

L_SHOULDER, R_SHOULDER = JOINT_INDEX["left_shoulder"], JOINT_INDEX["right_shoulder"]
L_ELBOW, R_ELBOW = JOINT_INDEX["left_elbow"], JOINT_INDEX["right_elbow"]
L_WRIST, R_WRIST = JOINT_INDEX["left_wrist"], JOINT_INDEX["right_wrist"]


def _joints(joints, min_frames: int = 4) -> np.ndarray:
    j = as_array("joints", joints, 3, (None, 3))
    if j.shape[0] < min_frames:
        raise EvalInputError(f"joints: need at least {min_frames} frames, got {j.shape[0]}")
    return j


def _lowpass(x: np.ndarray, sigma: float) -> np.ndarray:
    """(T,) gaussian low-pass of ``x (T,)`` with ``sigma`` frames; the ends are extended by
    odd reflection, so a steady turn keeps its rate up to the last frame."""
    r = min(int(np.ceil(3.0 * sigma)), len(x) - 1)
    if r < 1:
        return x.copy()
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    return np.convolve(np.pad(x, r, mode="reflect", reflect_type="odd"), k / k.sum(), mode="valid")


def reference_heading(joints: np.ndarray, fps: float = FPS, reference_s: float = 0.5) -> np.ndarray:
    """(T,) the pelvis facing low-passed with a gaussian of ``reference_s`` seconds (rad)."""
    return _lowpass(facing_yaw(joints), reference_s * fps)


def axial_rotations(joints, fps: float = FPS, reference_s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """(T,), (T,) axial rotation (rad, left +) of the pelvis and of the shoulder line
    against the reference heading."""
    j = _joints(joints)
    ref = reference_heading(j, fps, reference_s)
    pelvis = facing_yaw(j) - ref
    shoulders = facing_yaw(j, L_SHOULDER, R_SHOULDER)
    shoulders = shoulders - ref - 2.0 * np.pi * np.round((shoulders[0] - ref[0]) / (2.0 * np.pi))
    return pelvis, shoulders


def rotation_correlation(pelvis: np.ndarray, shoulders: np.ndarray) -> float:
    """Pearson correlation of two (M,) rotation series (0 when either is constant)."""
    a, b = pelvis - pelvis.mean(), shoulders - shoulders.mean()
    den = np.sqrt(np.sum(a * a) * np.sum(b * b))
    return float(np.sum(a * b) / den) if den > 1e-12 else 0.0


def elbow_angles(joints) -> np.ndarray:
    """(T, 2) geometric elbow flexion (rad, 0 = straight) of the left and right arm."""
    j = _joints(joints, 1)
    upper = j[:, [L_ELBOW, R_ELBOW]] - j[:, [L_SHOULDER, R_SHOULDER]]   # (T, 2, 3)
    fore = j[:, [L_WRIST, R_WRIST]] - j[:, [L_ELBOW, R_ELBOW]]           # (T, 2, 3)
    cos = np.sum(upper * fore, -1) / (np.linalg.norm(upper, axis=-1) * np.linalg.norm(fore, axis=-1) + 1e-12)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def wrist_fore_aft(joints, fps: float = FPS, reference_s: float = 0.5) -> np.ndarray:
    """(T, 2) wrist position (m) ahead of the pelvis along the reference heading, left and right."""
    j = _joints(joints)
    ref = reference_heading(j, fps, reference_s)
    fwd = np.stack([np.cos(ref), np.sin(ref)], -1)                        # (T, 2)
    rel = j[:, [L_WRIST, R_WRIST], :2] - j[:, PELVIS, None, :2]           # (T, 2, 2)
    return np.einsum("tsk,tk->ts", rel, fwd)


def stride_range(x: np.ndarray, window: int) -> np.ndarray:
    """(T,) max - min of ``x (T,)`` in a centred window of ``window`` frames (edges held)."""
    w = max(1, min(int(window), len(x)))
    lo = w // 2
    v = sliding_window_view(np.pad(x, (lo, w - 1 - lo), mode="edge"), w)   # (T, w)
    return v.max(1) - v.min(1)


def upper_body_figures(joints, fps: float = FPS, min_speed: float = 0.3, reference_s: float = 0.5,
                       window_s: float = 1.5) -> dict:
    """The figures above for one motion ``joints (T, 55, 3)``, as a flat dict.

    Keys: ``rotation_correlation`` (pelvis vs shoulder line), ``pelvis_rotation_deg``
    and ``shoulder_rotation_deg`` (peak to peak over a stride), ``elbow_range_deg``,
    ``elbow_mean_deg``, ``wrist_swing_m``, ``speed`` (mean m/s of the moving frames),
    ``moving_frames``.  Raises :class:`EvalInputError` when no frame moves faster
    than ``min_speed``.
    """
    j = _joints(joints)
    v = np.linalg.norm(pelvis_velocity(j, fps), axis=1)                   # (T,)
    moving = v > min_speed
    if not moving.any():
        raise EvalInputError(f"joints: the pelvis never moves faster than {min_speed} m/s; "
                             "upper-body walking figures need a walk")
    w = int(round(window_s * fps))
    pel, sho = axial_rotations(j, fps, reference_s)
    el = elbow_angles(j)
    wr = wrist_fore_aft(j, fps, reference_s)
    med = lambda x: float(np.median(stride_range(x, w)[moving]))          # noqa: E731
    return {"rotation_correlation": rotation_correlation(pel[moving], sho[moving]),
            "pelvis_rotation_deg": np.rad2deg(med(pel)),
            "shoulder_rotation_deg": np.rad2deg(med(sho)),
            "elbow_range_deg": np.rad2deg(0.5 * (med(el[:, 0]) + med(el[:, 1]))),
            "elbow_mean_deg": float(np.rad2deg(el[moving].mean())),
            "wrist_swing_m": 0.5 * (med(wr[:, 0]) + med(wr[:, 1])),
            "speed": float(v[moving].mean()), "moving_frames": int(moving.sum())}
