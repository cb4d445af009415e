"""Gait measures of a walking body from its SMPL-X joint positions.

Shapes: T frames, 55 SMPL-X joints (:mod:`demos_ros.core.body.joints`), C gait
cycles, P = 101 points of a normalised cycle (0-100 %).  The walking direction
(``heading``, yaw of travel, scalar or (T,)) is known; z is up.

* **Gait events (Zeni et al. 2008).**  Heel strike of a foot where its ankle
  is furthest ahead of the pelvis along the heading, toe-off where its toe
  (the SMPL-X foot joint, the ball of the foot) is furthest behind; extrema
  refined to sub-frame times by a parabola through the three frames around
  them (stride times need better than a frame: 1 frame is 3 % of a stride).
* **Cycles.**  Heel strike to the next heel strike of the same foot,
  resampled to 0-100 %; the first and last ``trim`` cycles of each foot
  (starting and stopping) are left out.
* **Knee angle** = geometric angle between the hip->knee and knee->ankle
  lines (0 = straight).  **Foot pitch** = elevation of the ankle->toe vector
  against the floor in the sagittal plane of the heading (past vertical it
  reads beyond 90 deg), relative to the flat foot of mid-stance (20-40 % of the
  cycle): heel rise at toe-off is the pitch there (heel up +), toe lift at
  heel strike minus the pitch there.  **Ankle dorsiflexion proxy** =
  90 deg - angle(ankle->knee, ankle->toe).  **Hip flexion** = sagittal angle
  of the thigh (hip->knee) from the trunk's downward axis (spine1->pelvis),
  forward +.
* **Jerk** = third finite difference of a joint's position x FPS^3 (m/s^3),
  p95 over the frames of the analysed cycles and both sides.
* **Knee re-extension before toe-off** = largest drop of the knee angle
  below its running maximum between the mid-stance minimum and the swing peak.
* **Lateral sway** = peak-to-peak pelvis excursion across the heading per
  stride (linear trend removed: straight walks).  **Speed** = pelvis
  displacement from the first to the last analysed left heel strike over
  that time.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.signal import find_peaks

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import FPS
from demos_ros.core.eval.checks import EvalInputError, as_array

PELVIS, SPINE1 = JOINT_INDEX["pelvis"], JOINT_INDEX["spine1"]
HIP = np.array([JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"]])
KNEE = np.array([JOINT_INDEX["left_knee"], JOINT_INDEX["right_knee"]])
ANKLE = np.array([JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]])
TOE = np.array([JOINT_INDEX["left_foot"], JOINT_INDEX["right_foot"]])
P = 101                                   # points of a normalised cycle (0..100 %)
MIN_EXCURSION = 0.05                      # m, prominence of a foot's fore-aft extremum that is a step


class GaitError(EvalInputError):
    """Too few gait cycles in the joints to measure (walk longer, or trim fewer cycles)."""


@dataclass(frozen=True)
class GaitEvents:
    """Sub-frame event times (frames, float) of each foot (index 0 left, 1 right)."""

    heel_strike: tuple[np.ndarray, np.ndarray]   # (n_f,) per foot
    toe_off: tuple[np.ndarray, np.ndarray]       # (m_f,) per foot


@dataclass(frozen=True)
class GaitMeasures:
    """Means over the analysed cycles of both feet (angles in degrees; see the module doc)."""

    cycles: int                      # analysed cycles, both feet
    cadence: float                   # steps/min
    stride_length: float             # m
    speed: float                     # m/s achieved
    stance_pct: float                # % of the cycle, heel strike to toe-off
    knee_heel_strike: float          # knee at 0 %
    knee_loading_peak: float         # max over 3-30 %
    knee_loading_peak_pct: float
    knee_midstance_min: float        # min over 25-50 %
    knee_swing_peak: float           # max over 50-95 %
    knee_swing_peak_pct: float
    knee_at_90: float                # knee at 90 % of the cycle
    knee_reextension: float          # worst drop before toe-off (all cycles)
    heel_rise_toe_off: float         # foot pitch (heel up) at toe-off
    toe_lift_heel_strike: float      # foot pitch (toes up) at heel strike
    ankle_swing_minus_loading: float  # dorsiflexion proxy at 80 % minus its mean over 5-12 %
    ankle_range: float               # max - min of the dorsiflexion proxy over the cycle
    hip_flexion_peak: float          # max hip flexion over the cycle
    ankle_jerk_p95: float            # m/s^3
    toe_jerk_p95: float              # m/s^3
    knee_jerk_p95: float             # m/s^3
    stride_time_cv: float            # % (std / mean of stride times, each foot's own mean)
    knee_peak_lr_diff: float         # |mean left - mean right| swing peak
    knee_peak_stride_sd: float       # std of the swing peak over strides (each foot's own mean)
    sway: float                      # m, lateral pelvis peak-to-peak per stride

    def as_dict(self) -> dict:
        return asdict(self)


def _heading_axes(heading, T: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit forward and left vectors (T, 2) of the heading (scalar or (T,))."""
    h = np.broadcast_to(np.asarray(heading, dtype=np.float64), (T,))
    fwd = np.stack([np.cos(h), np.sin(h)], -1)
    return fwd, np.stack([-fwd[:, 1], fwd[:, 0]], -1)


def _refined_extrema(y: np.ndarray, distance: int) -> np.ndarray:
    """Sub-frame times (n,) of the prominent maxima of ``y (T,)`` (parabolic refinement)."""
    k, _ = find_peaks(y, distance=max(1, distance), prominence=MIN_EXCURSION)
    k = k[(k > 0) & (k < len(y) - 1)]
    a, b, c = y[k - 1], y[k], y[k + 1]
    den = a - 2.0 * b + c
    d = np.where(np.abs(den) > 1e-12, 0.5 * (a - c) / np.where(np.abs(den) > 1e-12, den, 1.0), 0.0)
    return k + np.clip(d, -0.5, 0.5)


def gait_events(joints, heading, fps: float = FPS, min_stride_s: float = 0.6) -> GaitEvents:
    """Heel strikes and toe-offs of both feet by the Zeni method (see the module doc).

    ``joints (T, 55, 3)``; maxima closer than ``min_stride_s`` are one event.
    """
    J = as_array("gait: joints", joints, 3, (None, 3))
    fwd, _ = _heading_axes(heading, len(J))
    rel = J[:, :, :2] - J[:, PELVIS, None, :2]                        # (T, 55, 2) from the pelvis
    ahead = np.einsum("tjc,tc->tj", rel, fwd)                         # (T, 55) along the heading
    dist = int(min_stride_s * fps)
    hs = tuple(_refined_extrema(ahead[:, ANKLE[f]], dist) for f in (0, 1))
    to = tuple(_refined_extrema(-ahead[:, TOE[f]], dist) for f in (0, 1))
    return GaitEvents(hs, to)


def knee_angles(joints) -> np.ndarray:
    """(T, 2) deg, geometric knee angle of the left and right leg (0 = straight)."""
    J = np.asarray(joints, dtype=np.float64)
    a = J[:, KNEE] - J[:, HIP]                                        # (T, 2, 3) thigh
    b = J[:, ANKLE] - J[:, KNEE]                                      # (T, 2, 3) shank
    return _angle(a, b)


def foot_pitch(joints, heading=None) -> np.ndarray:
    """(T, 2) deg, elevation of the ankle above the toe along the foot (heel up +), raw.

    With ``heading`` (scalar or (T,)) the angle is taken in the sagittal plane of the walk
    (the ankle->toe vector's forward component), so a foot pitched past vertical (ankle ahead
    of the ball) reads beyond 90 deg.  Without it the horizontal part is the vector's length,
    and the angle folds back past vertical: a foot 10 deg past it reads 80.
    """
    J = np.asarray(joints, dtype=np.float64)
    v = J[:, TOE] - J[:, ANKLE]                                       # (T, 2, 3) ankle -> toe
    if heading is None:
        horiz = np.linalg.norm(v[..., :2], axis=-1)
    else:
        fwd, _ = _heading_axes(heading, len(J))
        horiz = np.einsum("tfc,tc->tf", v[..., :2], fwd)              # (T, 2) forward +
    return np.rad2deg(np.arctan2(-v[..., 2], horiz))


def ankle_dorsiflexion(joints) -> np.ndarray:
    """(T, 2) deg, 90 - angle(ankle->knee, ankle->toe): toes towards the shin +."""
    J = np.asarray(joints, dtype=np.float64)
    return 90.0 - _angle(J[:, KNEE] - J[:, ANKLE], J[:, TOE] - J[:, ANKLE])


def hip_flexion(joints, heading) -> np.ndarray:
    """(T, 2) deg, sagittal thigh angle from the trunk's downward axis, forward +."""
    J = np.asarray(joints, dtype=np.float64)
    fwd, _ = _heading_axes(heading, len(J))
    thigh = J[:, KNEE] - J[:, HIP]                                    # (T, 2, 3)
    down = J[:, PELVIS] - J[:, SPINE1]                                # (T, 3)

    def sagittal(v):                                                  # (..., 3) -> (..., ) angle in (fwd, z)
        x = np.einsum("t...c,tc->t...", v[..., :2], fwd)
        return np.arctan2(x, -v[..., 2])
    return np.rad2deg(sagittal(thigh) - sagittal(down)[:, None])


def jerk_p95(x, fps: float = FPS, frames=None) -> float:
    """p95 of the jerk magnitude (m/s^3) of positions ``x (T, ..., 3)`` (over ``frames`` if given)."""
    x = np.asarray(x, dtype=np.float64)
    j = np.linalg.norm(np.diff(x, 3, axis=0), axis=-1) * fps ** 3     # (T-3, ...)
    if frames is not None:
        k = np.asarray(frames, dtype=np.int64)
        j = j[k[(k >= 1) & (k < len(j) + 1)] - 1]                     # the difference centred at frame k
    return float(np.percentile(j, 95)) if j.size else float("nan")


def normalise_cycles(y: np.ndarray, strikes: np.ndarray) -> np.ndarray:
    """(C, P) signal ``y (T,)`` resampled over each cycle between consecutive ``strikes (C+1,)``."""
    pct = np.linspace(0.0, 1.0, P)
    t = strikes[:-1, None] + np.diff(strikes)[:, None] * pct          # (C, P) frame times
    return np.interp(t, np.arange(len(y)), y)


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, -1) / np.maximum(np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1), 1e-12)
    return np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0)))


def _window(c: np.ndarray, lo: int, hi: int, fn) -> tuple[np.ndarray, np.ndarray]:
    """Value and % position of ``fn`` (np.argmax / np.argmin) of cycles ``c (C, P)`` over lo..hi %."""
    k = fn(c[:, lo:hi + 1], axis=1) + lo
    return c[np.arange(len(c)), k], k.astype(np.float64)


def _reextension(knee: np.ndarray) -> np.ndarray:
    """(C,) largest drop below the running maximum between the mid-stance minimum and the swing peak."""
    lo = np.argmin(knee[:, 25:51], axis=1) + 25
    hi = np.argmax(knee[:, 50:96], axis=1) + 50
    idx = np.arange(P)
    inside = (idx >= lo[:, None]) & (idx <= hi[:, None])             # (C, P)
    y = np.where(inside, knee, -np.inf)
    run = np.maximum.accumulate(y, axis=1)
    return np.max(np.where(inside, run - knee, 0.0), axis=1)


def measure_gait(joints, heading, fps: float = FPS, trim: int = 1,
                 events: GaitEvents | None = None) -> GaitMeasures:
    """All gait measures (:class:`GaitMeasures`) of a walk ``joints (T, 55, 3)`` heading ``heading``.

    ``events``: gait events to use instead of :func:`gait_events` (e.g. from force plates).
    """
    J = as_array("gait: joints", joints, 3, (55, 3))
    ev = gait_events(J, heading, fps) if events is None else events
    knee, pitch = knee_angles(J), foot_pitch(J, heading)
    dorsi, hip = ankle_dorsiflexion(J), hip_flexion(J, heading)
    _, left = _heading_axes(heading, len(J))
    per = {k: [] for k in ("knee", "pitch", "dorsi", "hip", "to_pct", "stride", "to_pitch")}
    strides_rel, peaks = [], []
    frames = []
    for f in (0, 1):
        hs = ev.heel_strike[f]
        hs = hs[trim:len(hs) - trim] if trim else hs
        if len(hs) < 3:
            raise GaitError(f"gait: foot {f} has {len(hs)} heel strikes after trimming {trim} cycles "
                            "at each end (need >= 3): measure a longer walk")
        to = ev.toe_off[f]
        nxt = np.searchsorted(to, hs[:-1])                            # first toe-off after each strike
        ok = nxt < len(to)
        to_t = np.where(ok, to[np.minimum(nxt, len(to) - 1)], np.nan)
        dur = np.diff(hs)
        to_pct = 100.0 * (to_t - hs[:-1]) / dur                       # (C,)
        kc = normalise_cycles(knee[:, f], hs)                          # (C, P)
        per["knee"].append(kc)
        pc = normalise_cycles(pitch[:, f], hs)
        flat = np.median(pc[:, 20:41])
        per["pitch"].append(pc - flat)
        per["to_pitch"].append(np.interp(to_t, np.arange(len(J)), pitch[:, f]) - flat)
        per["dorsi"].append(normalise_cycles(dorsi[:, f], hs))
        per["hip"].append(normalise_cycles(hip[:, f], hs))
        per["to_pct"].append(to_pct)
        per["stride"].append(dur)
        strides_rel.append(dur / dur.mean())
        pk = kc[:, 50:96].max(1)
        peaks.append(pk)
        frames.append(np.arange(int(np.ceil(hs[0])), int(np.floor(hs[-1])) + 1))
    kc = np.concatenate(per["knee"])                                  # (C, P) both feet
    pc = np.concatenate(per["pitch"])
    dc = np.concatenate(per["dorsi"])
    hc = np.concatenate(per["hip"])
    lr_peak, lr_pct = _window(kc, 3, 30, np.argmax)
    sw_peak, sw_pct = _window(kc, 50, 95, np.argmax)
    frames = np.unique(np.concatenate(frames))
    # speed, stride, sway over whole left strides
    hsl = ev.heel_strike[0][trim:len(ev.heel_strike[0]) - trim] if trim else ev.heel_strike[0]
    tgrid = np.arange(len(J))
    pel = J[:, PELVIS, :2]
    p0 = np.array([np.interp(hsl[0], tgrid, pel[:, c]) for c in (0, 1)])
    p1 = np.array([np.interp(hsl[-1], tgrid, pel[:, c]) for c in (0, 1)])
    dt = (hsl[-1] - hsl[0]) / fps
    speed = float(np.linalg.norm(p1 - p0) / dt)
    lat = np.einsum("tc,tc->t", pel, left)
    k = frames[(frames >= hsl[0]) & (frames <= hsl[-1])]
    lat_k = lat[k] - np.polyval(np.polyfit(k, lat[k], 1), k)           # trend removed
    sl = normalise_cycles(np.interp(tgrid, k, lat_k), hsl)            # (C_left, P)
    sway = float(np.mean(sl.max(1) - sl.min(1)))
    strides = np.concatenate(per["stride"])
    to_pct_all = np.concatenate(per["to_pct"])
    return GaitMeasures(
        cycles=len(kc), cadence=float(2.0 * 60.0 * fps / strides.mean()),
        stride_length=float(speed * strides.mean() / fps), speed=speed,
        stance_pct=float(np.nanmean(to_pct_all)),
        knee_heel_strike=float(kc[:, 0].mean()),
        knee_loading_peak=float(lr_peak.mean()), knee_loading_peak_pct=float(lr_pct.mean()),
        knee_midstance_min=float(kc[:, 25:51].min(1).mean()),
        knee_swing_peak=float(sw_peak.mean()), knee_swing_peak_pct=float(sw_pct.mean()),
        knee_at_90=float(kc[:, 90].mean()),
        knee_reextension=float(_reextension(kc).max()),
        heel_rise_toe_off=float(np.nanmean(np.concatenate(per["to_pitch"]))),
        toe_lift_heel_strike=float(-pc[:, 0].mean()),
        ankle_swing_minus_loading=float((dc[:, 80] - dc[:, 5:13].mean(1)).mean()),
        ankle_range=float((dc.max(1) - dc.min(1)).mean()),
        hip_flexion_peak=float(hc.max(1).mean()),
        ankle_jerk_p95=jerk_p95(J[:, ANKLE], fps, frames),
        toe_jerk_p95=jerk_p95(J[:, TOE], fps, frames),
        knee_jerk_p95=jerk_p95(J[:, KNEE], fps, frames),
        stride_time_cv=float(100.0 * np.std(np.concatenate(strides_rel), ddof=1)),
        knee_peak_lr_diff=float(abs(peaks[0].mean() - peaks[1].mean())),
        knee_peak_stride_sd=float(np.std(np.concatenate([p - p.mean() for p in peaks]), ddof=1)),
        sway=sway,
    )
