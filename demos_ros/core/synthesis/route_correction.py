"""A*-guided route correction by velocity-spectrum blending (DEMOS §3.4).

The blended route R̈_T = (T̈_T, r̈_T) is turned about the vertical towards a planned path::

    T*          the A* path resampled with the step lengths of T̈ (same speed profile, the path's
                direction), K + 1 points from the path's first point, stopping at its end
    v*          = diff(T*)                                            (K, 2)
    v̈           = diff([T̈_{T−1}[0]; T̈_T])                             (K, 2)
    f*, f̈       = FFT(v*), FFT(v̈) along time
    f̄           = l f* + (1 − l) f̈,  l = 1 at frequencies <= cutoff_hz, 0 above
    v̄           = Real(IFFT(f̄))
    T̄(τ)        = T̈_{T−1}[0] + Σ_{x=0}^{τ} v̄[x]                       (K, 2), aligned with T̈_T
    M_rot       = Rz(θ), θ the signed angle from T̈_T[m] − T̈_T[0] to T̄[m] − T̄[0]
    R̈_T         ← M_rot R̈_T about the execution-frame position T̈_T[0]

Only x and y take part (A* paths are floor polylines); z of the positions is left as it is.
M_rot rotates the positions' x, y about T̈_T[0] (so the execution frame does not move and the
route's direction at frame m becomes that of T̄) and left-multiplies every root orientation.

Start point.  ``start`` is T̈_{T−1}[0], the pelvis position of the previous execution frame (the
frame the body showed last tick), as in the paper's T̄ formula; v̈[0] = T̈_T[0] − T̈_{T−1}[0] is
then the step the body makes this tick.  Without it (first tick) T̈_T[0] is used, v̈[0] = 0.

Frequencies.  K velocities at FPS = 30 Hz span 2 s, so the FFT bins lie 0.5 Hz apart (0, 0.5,
1, 1.5 … 15 Hz).  The default cut-off, 0.5 Hz, takes the bins 0 Hz (the mean velocity: where the
route gets to over the window) and 0.5 Hz (one bend per window) from the path and leaves
everything faster (the pelvis' lateral sway at the stride frequency, about 0.9 Hz, and its
bob at the step frequency, about 1.8 Hz) to the blended route.  Because the 0 Hz bin is the
path's, T̄ ends where T* does: T̄[K−1] − T̈_{T−1}[0] = T*[K] − T*[0].  ``np.fft.rfft``/``irfft``
are used: for real velocities and a filter that is even in frequency, Real(IFFT(f̄)) of the full
transform equals irfft of the blended half spectrum exactly.  The FFT treats the window as
periodic and the low-pass spreads a bend over the whole window, so T̄ anticipates bends: for a
1.2 m/s walk straight ahead and a path that turns 90° left after d metres, the route is turned
by about 76° (d = 0.2 m), 40° (0.5 m), 5° (1 m) and 15° (2 m; the bend near the window's end
leaks into the 0.5 Hz bin).

Turn limit (beyond the paper).  ``max_turn`` caps |θ| per tick; the paper applies the whole
angle every tick.  Because M_rot turns the execution frame's root too, a route that wobbles
at frame m (slow, uneven early frames of the hypotheses) otherwise yaws the body by up to
45° in one frame, back and forth from tick to tick; capped, the body turns at most
``max_turn`` per frame and keeps turning on the next ticks while the angle persists.

Degenerate cases (no rotation, angle 0, the body's route returned unchanged):

* a body whose path is None, has fewer than 2 points or is shorter than ``min_path_length``;
* standing still: T̈_T[m] − T̈_T[0] or T̄[m] − T̄[0] shorter than ``min_displacement``;
* a path shorter than the route is used as far as it goes: T* stops at the path's end (its
  later velocities are 0), so T̄ still heads along the path.

Cost (time.perf_counter, OMP_NUM_THREADS=1, K = 60, a 40-point path per body, median of 2000
calls, best of 3 runs, on the 2-core development machine while a training job kept both cores
busy): 0.19 ms per call at B = 1 and 0.32 ms at B = 8.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Optional, Sequence

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core.synthesis.latent import LatentError, LatentMotion

__all__ = ["RouteCorrection", "RouteCorrectionConfig", "correct_route", "desired_trajectory",
           "lowpass", "path_trajectory"]


@dataclass(frozen=True)
class RouteCorrectionConfig:
    """Settings of the A*-guided route correction (to be gathered into the synthesis configuration)."""

    # Hz, cut-off of the low-pass l: velocity-spectrum bins at or below it come from the A* path,
    # the others from the blended route (the paper does not give it; 0.5 Hz keeps the 0 and 0.5 Hz
    # bins of the 2 s window, see the module docstring).
    cutoff_hz: float = 0.5
    # m, future frame at which the angle between T̈ and T̄ is measured (paper m = 15).
    m: int = 15
    # m, below this displacement of T̈ or T̄ over frames 0..m the body counts as standing still and
    # is not turned (not in the paper; 5 cm in 0.5 s is a speed of 0.1 m/s).
    min_displacement: float = 0.05
    # m, a path shorter than this gives no correction (not in the paper: the body is at its goal).
    min_path_length: float = 0.05
    # rad, beyond the paper: the largest |M_rot| angle applied in one tick (None: the paper's
    # full angle).  M_rot also turns the execution frame's root, so the full angle turns the body
    # by up to tens of degrees in one frame when the blended route wobbles; people turn a few
    # degrees per frame (<= 10°/frame in sharp turns), and the rest of the angle is applied on
    # the following ticks.
    max_turn: Optional[float] = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.cutoff_hz) and self.cutoff_hz >= 0):
            raise ValueError(f"RouteCorrectionConfig.cutoff_hz must be >= 0 Hz, got {self.cutoff_hz!r}")
        if int(self.m) != self.m or self.m < 1:
            raise ValueError(f"RouteCorrectionConfig.m must be a positive frame index (paper 15), got {self.m!r}")
        if self.min_displacement < 0 or self.min_path_length < 0:
            raise ValueError("RouteCorrectionConfig.min_displacement and min_path_length must be >= 0, got "
                             f"{self.min_displacement!r}, {self.min_path_length!r}")
        if self.max_turn is not None and not (np.isfinite(self.max_turn) and self.max_turn > 0):
            raise ValueError(f"RouteCorrectionConfig.max_turn must be > 0 rad per tick or None (paper: no limit), "
                             f"got {self.max_turn!r}")


class RouteCorrection(NamedTuple):
    """Result of :func:`correct_route`."""

    latent: LatentMotion     # the corrected latent motion
    angle: np.ndarray        # (B,) rad, z-rotation M_rot applied to each body (0 where none)


def lowpass(K: int, cutoff_hz: float, fps: float = FPS) -> np.ndarray:
    """(K // 2 + 1,) filter l over the rfft bins of K samples at ``fps``: 1 up to ``cutoff_hz``, 0 above."""
    freq = np.fft.rfftfreq(K, d=1.0 / fps)                        # (K//2+1,) Hz
    return (freq <= cutoff_hz * (1.0 + 1e-9)).astype(np.float64)


def _pack_paths(paths: Sequence[Optional[np.ndarray]], B: int, min_length: float):
    """Ragged paths -> (B, P, 2) padded with each path's last point, (B, P) arc lengths, (B,) valid."""
    if len(paths) != B:
        raise LatentError(f"correct_route: expected one path (or None) per body, {B}, got {len(paths)}")
    arrays = []
    for b, p in enumerate(paths):
        if p is None:
            arrays.append(None)
            continue
        a = np.asarray(p, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] < 2 or not np.isfinite(a).all():
            raise LatentError(f"correct_route: path {b} must be a finite (P, 2) polyline (x, y in m, world "
                              f"frame; a third column is ignored), got shape {a.shape}")
        arrays.append(a[:, :2])
    P = max([2] + [len(a) for a in arrays if a is not None])
    pts = np.zeros((B, P, 2))                                     # (B, P, 2)
    for b, a in enumerate(arrays):
        if a is not None and len(a):
            pts[b, :len(a)] = a
            pts[b, len(a):] = a[-1]                               # zero-length padding segments
    seg = np.linalg.norm(np.diff(pts, axis=1), axis=-1)           # (B, P-1)
    cum = np.concatenate([np.zeros((B, 1)), np.cumsum(seg, axis=1)], axis=1)   # (B, P)
    valid = np.array([a is not None and len(a) >= 2 for a in arrays]) & (cum[:, -1] >= max(min_length, 1e-9))
    return pts, cum, valid


def path_trajectory(points: np.ndarray, cum: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """T* (B, K+1, 2): the padded paths ``points`` (B, P, 2) with arc lengths ``cum`` (B, P)
    sampled at the arc lengths 0, steps[0], steps[0] + steps[1], … (``steps`` (B, K) >= 0),
    clamped to each path's end; every query is linear along the path's segment (np.interp's rule)."""
    B, P, _ = points.shape
    s = np.concatenate([np.zeros((B, 1)), np.cumsum(steps, axis=1)], axis=1)   # (B, K+1)
    s = np.minimum(s, cum[:, -1:])
    # one searchsorted over all rows: row b is shifted by b * (max length + 1) so rows stay sorted
    shift = np.arange(B)[:, None] * (cum[:, -1].max() + 1.0)      # (B, 1)
    flat = np.searchsorted((cum + shift).ravel(), (s + shift).ravel(), side="right") - 1   # (B*(K+1),)
    i = flat.reshape(s.shape) - np.arange(B)[:, None] * P         # (B, K+1) segment within the row
    i = np.clip(i, 0, P - 2)
    c0 = np.take_along_axis(cum, i, axis=1)                       # (B, K+1)
    seg = np.take_along_axis(cum, i + 1, axis=1) - c0             # (B, K+1)
    f = np.clip(np.where(seg > 0, (s - c0) / np.where(seg > 0, seg, 1.0), 0.0), 0.0, 1.0)
    p0 = np.take_along_axis(points, i[..., None], axis=1)         # (B, K+1, 2)
    p1 = np.take_along_axis(points, i[..., None] + 1, axis=1)     # (B, K+1, 2)
    return p0 + f[..., None] * (p1 - p0)


def desired_trajectory(route_xy: np.ndarray, start_xy: np.ndarray, target_xy: np.ndarray,
                       cutoff_hz: float, fps: float = FPS) -> np.ndarray:
    """T̄ (B, K, 2) from T̈_T (B, K, 2), T̈_{T−1}[0] (B, 2) and T* (B, K+1, 2) by spectrum blending."""
    K = route_xy.shape[1]
    v_route = np.diff(np.concatenate([start_xy[:, None], route_xy], axis=1), axis=1)   # (B, K, 2) v̈
    v_path = np.diff(target_xy, axis=1)                           # (B, K, 2) v*
    l = lowpass(K, cutoff_hz, fps)[None, :, None]                 # (1, K//2+1, 1)
    f_bar = l * np.fft.rfft(v_path, axis=1) + (1.0 - l) * np.fft.rfft(v_route, axis=1)  # (B, K//2+1, 2) f̄
    v_bar = np.fft.irfft(f_bar, n=K, axis=1)                      # (B, K, 2) v̄
    return start_xy[:, None] + np.cumsum(v_bar, axis=1)           # (B, K, 2) T̄


def correct_route(latent: LatentMotion, paths: Sequence[Optional[np.ndarray]],
                  cfg: RouteCorrectionConfig = RouteCorrectionConfig(),
                  start: Optional[np.ndarray] = None) -> RouteCorrection:
    """Turn each body's route of ``latent`` towards its A* path; see the module docstring.

    ``paths``: one (P, 2) polyline (x, y, world frame, from the body's current position towards
    its goal) or None per body.  ``start`` (B, 2) or (B, 3): T̈_{T−1}[0], the previous execution
    frame's pelvis position (None: T̈_T[0]).  Returns the corrected motion and the angle applied.
    """
    B, K = latent.batch, latent.horizon
    if cfg.m >= K:
        raise LatentError(f"correct_route: m = {cfg.m} must be < K = {K} frames")
    route_xy = latent.t[..., :2]                                  # (B, K, 2) T̈_T
    if start is None:
        start_xy = route_xy[:, 0]                                 # (B, 2)
    else:
        start = np.asarray(start, dtype=np.float64)
        if start.ndim != 2 or start.shape[0] != B or start.shape[1] not in (2, 3) or not np.isfinite(start).all():
            raise LatentError(f"correct_route: start must be a finite ({B}, 2) or ({B}, 3) array of "
                              f"previous execution-frame positions, got shape {start.shape}")
        start_xy = start[:, :2]
    points, cum, valid = _pack_paths(paths, B, cfg.min_path_length)
    if not valid.any():
        return RouteCorrection(latent, np.zeros(B))

    steps = np.linalg.norm(np.diff(np.concatenate([start_xy[:, None], route_xy], axis=1), axis=1), axis=-1)  # (B, K) |v̈|
    target = path_trajectory(points, cum, steps)                  # (B, K+1, 2) T*
    desired = desired_trajectory(route_xy, start_xy, target, cfg.cutoff_hz)   # (B, K, 2) T̄

    a = route_xy[:, cfg.m] - route_xy[:, 0]                       # (B, 2) T̈[m] − T̈[0]
    d = desired[:, cfg.m] - desired[:, 0]                         # (B, 2) T̄[m] − T̄[0]
    angle = np.arctan2(a[:, 0] * d[:, 1] - a[:, 1] * d[:, 0], (a * d).sum(-1))   # (B,) signed, a -> d
    moving = (np.linalg.norm(a, axis=-1) >= max(cfg.min_displacement, 1e-9)) & \
             (np.linalg.norm(d, axis=-1) >= max(cfg.min_displacement, 1e-9))
    turned = valid & moving                                       # (B,)
    angle = np.where(turned, angle, 0.0)                          # (B,)
    if cfg.max_turn is not None:
        angle = np.clip(angle, -cfg.max_turn, cfg.max_turn)       # (B,) at most max_turn per tick

    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]         # (B, 1)
    pivot = route_xy[:, :1]                                       # (B, 1, 2) T̈_T[0]
    rel = route_xy - pivot                                        # (B, K, 2)
    t = latent.t.copy()
    t[..., 0] = pivot[..., 0] + c * rel[..., 0] - s * rel[..., 1]
    t[..., 1] = pivot[..., 1] + s * rel[..., 0] + c * rel[..., 1]
    r6 = latent.r6.copy()                                         # (B, K, 6): Rz R rotates both columns
    for col in (0, 3):
        x, y = latent.r6[..., col], latent.r6[..., col + 1]
        r6[..., col] = c * x - s * y
        r6[..., col + 1] = s * x + c * y
    keep = ~turned[:, None, None]                                 # (B, 1, 1) bodies left bit for bit
    t = np.where(keep, latent.t, t)
    r6 = np.where(keep, latent.r6, r6)
    return RouteCorrection(LatentMotion(t, r6, latent.pose, latent.state_prob, latent.phase), angle)
