"""Walking along a planned path: footsteps, phase-driven gait, planted stance feet.

Plan (all vectorised over frames):

1. **Footsteps.**  The path (world xy polyline, from the A* planner) is
   parameterised by arc length ``s``.  Step lengths follow the cadence law
   of :class:`MotionConfig` at the walking speed, ramped up over the first
   ``accel_steps`` steps and down over the last ones; the last step closes
   the feet side by side at the path end.  Footprint ``i`` (the ankle of a
   flat foot) lies at ``s = x_i`` offset sideways by half the step width,
   turned to the heading there.  The heading follows the path tangent and
   blends into the start yaw (first metre) and the requested end yaw (last
   metre), so a walker can turn to face away from a seat in its last steps.
2. **Timing.**  Step ``i`` lasts ``tau_i = 60 / cadence``; its swing foot
   lifts ``2 * double_support * tau_i`` after the previous heel strike and
   lands at ``T_i``; a step whose foot would swing faster than
   ``max_joint_step`` per frame (the outer foot of a tight turn) is slowed.
   Phase: 0 at each left heel strike, 0.5 at each right one, linear in
   between (one cycle per stride).
3. **Feet.**  In stance a foot is fixed on its footprint; it rolls over the
   heel after heel strike and over the toes before toe-off (the pivot
   points stay on the floor, the toes stay flat), so stance feet do not
   slide.  In swing the foot joint follows the path (beside it, as its
   footprints do; in a turn it goes round the corner instead of cutting it)
   with a smooth trapezoidal speed (flat top, so its peak speed is only
   ``SWING_PEAK_FACTOR`` above the mean) from its toe-off to its heel-strike
   position while the foot pitches back; the ankle follows, lifted by a
   bump sized so that the knee
   reaches ``knee_swing_peak_deg`` early in swing, and raised further where
   the toe or heel would come closer than ``foot_clearance`` to the floor.
4. **Pelvis.**  Arc length of the pelvis interpolated (monotone cubic)
   through the midpoints of the feet at heel strikes; lateral sway towards
   the stance foot, vertical bob (high in single support), obliquity and
   axial rotation as keyframes of the step events; yaw = heading smoothed
   in time.  The height is then lowered where a leg could not reach its
   foot (stance knee kept >= 4 deg), with a filter that never raises it.
5. **Legs** are solved by the caller with two-link IK (:mod:`.pose`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.ik import distance_for_knee_angle, knee_angle_for_distance
from demos_ros.core.procedural.skeleton import ANKLES, HIPS, KNEES, L_ANKLE, TOES, Skeleton, rot_x, rot_y, rot_z
from demos_ros.core.procedural.stand import ELBOW_REST, Stand, smoothstep, standing_height, wrap
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState

SIDE = np.array([1.0, -1.0])    # lateral sign of the left / right foot
PREP = 0.25                     # s, weight shift before the first step
SETTLE = 0.3                    # s, after the closing step
MIN_KNEE_STANCE = np.deg2rad(4.0)
WALK_CROUCH = 0.025             # m, the pelvis walks this much below standing height (stance knee flexion)
ARM_CLEAR_MIN = 0.28            # m, free space around the pelvis below which the arms do not swing
ARM_CLEAR_RANGE = 0.12          # m, ... and above ARM_CLEAR_MIN + this they swing fully
LOOK_AHEAD = 0.08               # m, the swing clears the floor this far ahead of the toes
STEP_SLOWDOWN = 4.0             # step duration grows by this per metre of height change
LATE_SWING = 0.6                # share of the swing after which the swinging leg reaches for the floor
SWING_RAMP = 0.12               # share of the swing spent accelerating (and decelerating) the foot


class WalkError(ValueError):
    """A walk cannot be built from these inputs (e.g. a path with fewer than 2 points)."""


@dataclass(frozen=True)
class Footsteps:
    """Planned steps: step i (1..n) lands foot ``foot[i]`` at ``T[i]`` on ``pos[i]``."""

    foot: np.ndarray     # (n+1,) int: 0 left / 1 right (index 0 unused)
    T: np.ndarray        # (n+1,) s heel-strike times; T[0] = start of the first step
    tau: np.ndarray      # (n+1,) s step durations (tau[0] unused)
    pos: np.ndarray      # (n+1, 3) ankle footprints (index 0 unused)
    yaw: np.ndarray      # (n+1,) footprint yaws
    x: np.ndarray        # (n+1,) arc length of each footprint along the path (x[0] = 0)
    ramp: np.ndarray     # (n+1,) step-length ramp factor in (0, 1]
    lat: np.ndarray      # (n+1,) lateral offset of each footprint from the path (left +)


class PathCurve:
    """Arc-length parameterised polyline with floor heights and smoothed tangent yaw."""

    def __init__(self, xy: np.ndarray, z: np.ndarray):
        xy = np.asarray(xy, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[0] < 2 or xy.shape[1] != 2:
            raise WalkError(f"walk: the path must be (P >= 2, 2) points, got {xy.shape}")
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-6])
        self.xy, self.z = xy[keep], np.asarray(z, dtype=np.float64)[keep]
        self.s = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-6])])
        self.length = float(self.s[-1])
        n = max(2, int(np.ceil(self.length / 0.02)) + 1)
        sg = np.linspace(0.0, self.length, n)
        p = self.at(sg)
        d = np.gradient(p, axis=0) if n > 2 else np.diff(p, axis=0).repeat(2, 0)
        yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        self._sg = sg
        self._yaw = gaussian_filter1d(yaw, sigma=max(1.0, 0.1 / 0.02), mode="nearest")

    def at(self, s: np.ndarray) -> np.ndarray:
        """(N, 2) xy at arc lengths (N,)."""
        s = np.asarray(s, dtype=np.float64)
        return np.stack([np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])], -1)

    def floor(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self.s, self.z)

    def tangent_yaw(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self._sg, self._yaw)


def heading_profile(curve: PathCurve, yaw0: float, yaw1: float | None):
    """Heading h(s): path tangent, blended into ``yaw0`` at the start and ``yaw1`` at the end."""
    L = curve.length
    D0 = min(0.8, 0.5 * L)
    D1 = min(1.2, 0.6 * L)

    ht0 = float(curve.tangent_yaw(np.array([0.0]))[0])
    y0 = ht0 + float(wrap(yaw0 - ht0))                 # start yaw, unwrapped next to the tangent
    end_t = float(curve.tangent_yaw(np.array([L]))[0])
    y1 = None if yaw1 is None else end_t + float(wrap(yaw1 - end_t))

    def h(s):
        s = np.asarray(s, dtype=np.float64)
        ht = curve.tangent_yaw(s)
        w0 = smoothstep(s / max(D0, 1e-6))
        out = ht + (1.0 - w0) * (y0 - ht)
        if y1 is not None:
            w1 = smoothstep((s - (L - D1)) / max(D1, 1e-6))
            out = out + w1 * (y1 - out)
        return out
    return h


def level_footprints(sk: Skeleton, curve: PathCurve, heading, x: np.ndarray, lat: np.ndarray,
                     floor_fn, n: int, max_shift: float = 0.2, tolerance: float = 0.03) -> np.ndarray:
    """Footprint arc lengths ``x (n+1,)`` moved so no foot straddles a floor edge (kerb, step).

    A footprint whose heel-to-toe floor heights (a little beyond the foot: the
    floor grid is coarse) differ by more than ``tolerance`` is moved along the
    path by the smallest shift up to ``max_shift`` that puts the whole foot on
    one level, as people adjust their steps before a kerb.  Steps 1..n-2 move;
    neighbouring footprints keep at least half their planned spacing.
    """
    d = np.arange(1, int(round(max_shift / 0.05)) + 1) * 0.05
    shifts = np.concatenate([[0.0], np.stack([d, -d], -1).ravel()])                  # (K,) 0, +-5 cm, ...
    along = np.linspace(sk.heel[0] - 0.04, sk.toe_tip[0] + 0.05, 6) + sk.rest[L_ANKLE, 0]  # (6,) foot frame
    xs = np.clip(x[:, None] + shifts[None], 0.0, curve.length)                      # (n+1, K)
    yaw = heading(xs)
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    p = curve.at(xs.ravel()).reshape(*xs.shape, 2)
    px = p[..., :1] + c * along - s * lat[:, None, None]
    py = p[..., 1:] + s * along + c * lat[:, None, None]
    under = np.asarray(floor_fn(np.stack([px, py], -1).reshape(-1, 2)), dtype=np.float64).reshape(px.shape)
    spread = np.nanmax(under, -1) - np.nanmin(under, -1)                             # (n+1, K)
    level = ~(spread > tolerance)                                                    # NaN-only: level
    out = x.copy()
    for i in range(1, n - 1):
        if level[i, 0]:
            continue
        gap0 = out[i] - out[i - 1]
        gap1 = x[i + 1] - x[i]
        for k in np.flatnonzero(level[i]):
            xi = xs[i, k]
            if xi - out[i - 1] >= 0.5 * gap0 and x[i + 1] - xi >= 0.5 * gap1:
                out[i] = xi
                break
    return out


class FootJointPath:
    """Where a foot joint is when its flat foot stands at arc length ``s``, ``lat`` beside the path.

    A swinging foot follows this curve between its footprints (as the walker
    follows the path), so in a turn it stays in the planned corridor instead
    of cutting the corner on a straight chord.
    """

    def __init__(self, sk: Skeleton, curve: PathCurve, heading, side: int):
        joint = sk.rest[TOES[side]] - sk.rest[ANKLES[side]]
        self.ankle_fwd = sk.rest[L_ANKLE, 0]            # the flat-foot ankle ahead of the path point
        self.fwd = self.ankle_fwd + joint[0]             # the foot joint ahead of the path point
        self.left = joint[1]                             # beside the footprint's lateral offset
        self.curve, self.heading = curve, heading

    def __call__(self, s: np.ndarray, lat: np.ndarray, ankle: bool = False) -> np.ndarray:
        """(N, 2) joint (or, with ``ankle``, ankle) xy for arc lengths ``s (N,)`` and
        lateral offsets ``lat (N,)``."""
        p = self.curve.at(s)
        h = self.heading(s)
        c, sn = np.cos(h), np.sin(h)
        x, y = (self.ankle_fwd, lat) if ankle else (self.fwd, lat + self.left)
        return p + np.stack([c * x - sn * y, sn * x + c * y], -1)

    def peak_length(self, s0, s1, lat0, lat1, samples: int = 17) -> np.ndarray:
        """(N,) the foot joint's (or the ankle's, if longer) way from ``(s0, lat0)`` to
        ``(s1, lat1)`` (each (N,)) as if all of it were as long per unit of ``s`` as its
        longest stretch (the outer foot in a turn).

        A swing that runs uniformly in ``s`` peaks at this length over its duration.
        """
        m = np.linspace(0.0, 1.0, samples)
        S = s0[:, None] + (s1 - s0)[:, None] * m
        Y = lat0[:, None] + (lat1 - lat0)[:, None] * m
        out = np.zeros(len(S))
        for ankle in (False, True):                      # the foot joint and the ankle it carries
            q = self(S.ravel(), Y.ravel(), ankle).reshape(*S.shape, 2)
            out = np.maximum(out, (samples - 1) * np.linalg.norm(np.diff(q, axis=1), axis=-1).max(1))
        return out


def plan_footsteps(sk: Skeleton, cfg: MotionConfig, curve: PathCurve, heading, speed: float,
                   first_foot: int, floor_fn=None, start_feet=None) -> Footsteps:
    """Footstep positions and heel-strike times along ``curve`` (see the module doc).

    ``start_feet (2, 3)``: the ankles of the standing start (left, right).
    """
    L = curve.length
    # dynamic similarity: lengths scale with the leg, times with its square root
    leg = sk.leg_length / cfg.reference_leg_length
    ell = leg * float(cfg.step_length(speed / np.sqrt(leg)))
    A = cfg.accel_steps
    best = None
    for n in range(2, 400):                                   # fewest steps not longer than ell
        i = np.arange(1, n)                                   # moving steps 1..n-1
        r = np.minimum(1.0, np.minimum(i + 0.5, n - i + 0.5) / (A + 1))
        tot = ell * r.sum()
        best = (0.0, n, r, tot)
        if tot >= L:
            break
    _, n, r, tot = best
    ells = r * ell * (L / tot)                                # (n-1,)
    x = np.concatenate([[0.0], np.cumsum(ells), [L]])         # (n+1,) footprint arc lengths
    x[n - 1] = L
    ramp = np.concatenate([[0.0], r, [r[-1]]])
    foot = (first_foot + np.arange(n + 1) + 1) % 2            # step 1 -> first_foot
    foot[0] = 1 - first_foot
    width = np.full(n + 1, 0.5 * cfg.step_width)
    stand_w = 0.5 * abs(sk.rest[L_ANKLE, 1] - sk.rest[L_ANKLE + 1, 1])
    width[n - 1:] = stand_w
    if floor_fn is not None:
        x = level_footprints(sk, curve, heading, x, SIDE[foot] * width, floor_fn, n)
    ell_i = np.concatenate([[0.0], np.diff(x)[:n - 1], [ells[-1]]])
    a, b = cfg.cadence_at_rest, cfg.cadence_per_speed
    tau = np.sqrt(leg) * (60.0 - b * ell_i / leg) / a        # s per step (cadence law, scaled)
    tau[0] = 0.0
    yaw = heading(x)
    p = curve.at(x)
    c, s = np.cos(yaw), np.sin(yaw)
    ax = sk.rest[L_ANKLE, 0]
    lat = SIDE[foot] * width
    pos = np.stack([p[:, 0] + c * ax - s * lat, p[:, 1] + s * ax + c * lat,
                    curve.floor(x) + sk.ankle_height], axis=-1)
    if floor_fn is not None:
        # a foot rests on the highest floor under its heel, toe and tip (steps, kerbs)
        # (the grid is coarse: sample a little beyond the heel and the toe tip)
        pts = np.stack([sk.heel - [0.04, 0.0, 0.0], sk.toe, sk.toe_tip + [0.05, 0.0, 0.0]])[:, :2]  # (3, 2)
        R2 = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)           # (n+1, 2, 2)
        xy = pos[:, None, :2] + np.einsum("nij,kj->nki", R2, pts)                  # (n+1, 3, 2)
        under = np.asarray(floor_fn(xy.reshape(-1, 2)), dtype=np.float64).reshape(len(pos), 3)
        top = np.nanmax(np.where(np.isfinite(under), under, -np.inf), axis=1)
        pos[:, 2] = np.where(np.isfinite(top), np.maximum(pos[:, 2], top + sk.ankle_height), pos[:, 2])
    # steps up or down are taken more slowly (the swing foot travels further)
    prev = np.concatenate([[pos[0, 2]] * 2, pos[:-2, 2]])                            # same foot, 2 steps back
    if start_feet is not None:
        prev[1:3] = start_feet[foot[1:3], 2]
    dz = np.abs(pos[:, 2] - prev)
    dz[0] = 0.0
    tau = tau * (1.0 + STEP_SLOWDOWN * dz)
    # no step swings its foot joint faster than max_joint_step per frame: the outer
    # foot of a tight turn travels further than a straight stride, and is slowed
    x_from = np.concatenate([[0.0, 0.0], x[:-2]])                                   # same foot, 2 steps back
    x_from[1:3] = 0.0                                                               # the standing start
    lat_from = np.concatenate([lat[:2], lat[:-2]])
    lat_from[1:3] = lat[1:3]
    travel = np.zeros(n + 1)
    for f in (0, 1):
        i = np.flatnonzero(foot[1:] == f) + 1
        travel[i] = FootJointPath(sk, curve, heading, f).peak_length(x_from[i], x[i], lat_from[i], lat[i])
    swing_share = 1.0 - 2.0 * double_support(cfg, speed)
    tau = np.maximum(tau, travel * SWING_PEAK_FACTOR / (swing_share * cfg.max_joint_step * cfg.fps))
    T = PREP + np.cumsum(tau)                                 # (n+1,), T[0] = PREP
    return Footsteps(foot, T, tau, pos, yaw, x, ramp, lat)


_U = np.linspace(0.0, 1.0, 1001)
_VEL = smoothstep(_U / SWING_RAMP) * smoothstep((1.0 - _U) / SWING_RAMP)
_POS = np.concatenate([[0.0], np.cumsum(0.5 * (_VEL[1:] + _VEL[:-1]))])
_POS /= _POS[-1]
#: peak / mean horizontal swing-foot speed of :func:`swing_profile`
SWING_PEAK_FACTOR = float(_VEL.max() / _VEL.mean())


def swing_profile(u: np.ndarray) -> np.ndarray:
    """Horizontal progress 0 -> 1 of a swinging foot over swing time u in [0, 1].

    Smooth trapezoidal speed (ramps of ``SWING_RAMP``): zero speed at lift-off
    and heel strike, a flat top, so the peak foot speed stays only
    ``SWING_PEAK_FACTOR`` above the mean (a minimum-jerk profile peaks at 1.9x).
    """
    return np.interp(np.clip(u, 0.0, 1.0), _U, _POS)


def double_support(cfg: MotionConfig, speed):
    """Share of the gait cycle in double support at each end of stance; shrinks with speed.

    ``cfg.double_support`` at 1.3 m/s, ~0.076 at 1.6 m/s (fast walking: stance
    ~57 % of the cycle), at most 0.15 when slow.  Scalar or array ``speed``.
    """
    out = np.clip(cfg.double_support + 0.08 * (1.3 - np.asarray(speed, dtype=np.float64)), 0.06, 0.15)
    return float(out) if out.ndim == 0 else out


def max_speed(cfg: MotionConfig) -> float:
    """Fastest straight walk whose foot joints move at most ``cfg.max_joint_step`` per frame.

    A swinging foot covers a stride (two steps) in ``1 - 2 ds`` of a step
    period, i.e. ``2 v / (1 - 2 ds)`` on average, and the foot joint (the
    fastest joint of a walker, driven by :func:`swing_profile`) peaks at
    ``SWING_PEAK_FACTOR`` times that.  Faster requested speeds are clamped to
    this; :func:`plan_footsteps` also slows single steps (outer foot in a turn).
    """
    vs = np.linspace(0.3, 2.5, 221)
    peak = 2.0 * vs / (1.0 - 2.0 * double_support(cfg, vs)) * SWING_PEAK_FACTOR / cfg.fps
    ok = peak <= cfg.max_joint_step
    return float(vs[ok].max()) if ok.any() else float(vs[0])


def _pivot_pose(pos, yaw, pitch, pivot):
    """Ankle (N, 3) and foot rotation (N, 3, 3) of a foot pitched about a sole pivot.

    ``pos (N, 3)`` flat-foot ankle, ``pivot (N, 3)`` pivot relative to the
    ankle in the foot frame.
    """
    Rz = rot_z(yaw)
    Rf = Rz @ rot_y(pitch)
    pw = pos + np.einsum("nij,nj->ni", Rz, pivot)
    return pw - np.einsum("nij,nj->ni", Rf, pivot), Rf


def foot_trajectory(sk: Skeleton, cfg: MotionConfig, stances: list[tuple], times: np.ndarray,
                    side: int, path: FootJointPath):
    """One foot (``side`` 0 left, 1 right) over ``times (T,)``.

    ``stances``: list of ``(land, lift, pos (3,), yaw, tau_land, tau_lift, x,
    lat)`` in time order (``land = -inf`` for a foot already standing, ``lift =
    inf`` for one that stays; ``x``, ``lat``: where the footprint lies along and
    beside the path).  In swing the foot joint follows ``path``.  Returns
    ``ankle (T, 3), foot_R (T, 3, 3), toe (T,), swing_u (T,) (NaN in stance),
    swing_k (T,) int (-1 in stance), contact (T,) bool``.
    """
    Tn = len(times)
    joint = sk.rest[TOES[side]] - sk.rest[ANKLES[side]]         # (3,) foot joint from the ankle, foot frame
    land = np.array([s[0] for s in stances])
    lift = np.array([s[1] for s in stances])
    pos = np.array([s[2] for s in stances])
    yaw = np.array([s[3] for s in stances])
    xs = np.array([s[6] for s in stances])
    lats = np.array([s[7] for s in stances])
    hr = 0.12 * np.array([s[4] for s in stances])             # heel-rocker durations
    tr = np.minimum(0.45 * np.array([s[5] for s in stances]), 0.45 * (lift - land))
    psi_to = np.deg2rad(cfg.toe_off_pitch_deg)
    psi_hs = np.deg2rad(cfg.heel_strike_pitch_deg)
    k = np.clip(np.searchsorted(land, times, side="right") - 1, 0, len(stances) - 1)
    in_stance = times <= lift[k]
    ankle = np.empty((Tn, 3))
    foot_R = np.empty((Tn, 3, 3))
    toe = np.zeros(Tn)
    heel, toep = np.broadcast_to(sk.heel, (Tn, 3)), np.broadcast_to(sk.toe, (Tn, 3))

    # stance: heel rocker, flat, toe rocker
    ts, ks = times[in_stance], k[in_stance]
    u_h = (ts - land[ks]) / np.where(np.isfinite(hr[ks]) & (hr[ks] > 0), hr[ks], 1.0)
    heel_ph = np.isfinite(land[ks]) & (u_h < 1.0)
    u_t = (ts - (lift[ks] - tr[ks])) / np.where(np.isfinite(tr[ks]) & (tr[ks] > 0), tr[ks], 1.0)
    toe_ph = np.isfinite(lift[ks]) & (u_t > 0.0)
    pitch = np.zeros(len(ts))
    pitch[heel_ph] = -psi_hs * (1.0 - smoothstep(u_h[heel_ph]))
    pitch[toe_ph] = psi_to * smoothstep(u_t[toe_ph])
    piv = np.where(toe_ph[:, None], toep[:len(ts)], heel[:len(ts)])
    a_s, R_s = _pivot_pose(pos[ks], yaw[ks], pitch, piv)
    ankle[in_stance], foot_R[in_stance] = a_s, R_s
    toe[in_stance] = -np.maximum(pitch, 0.0)

    # swing between stance k and k+1
    sw = ~in_stance
    swing_u = np.full(Tn, np.nan)
    swing_k = np.full(Tn, -1)
    if sw.any():
        tw, kw = times[sw], k[sw]
        kn = np.minimum(kw + 1, len(stances) - 1)
        u = np.clip((tw - lift[kw]) / (land[kn] - lift[kw]), 0.0, 1.0)
        a0, R0 = _pivot_pose(pos[kw], yaw[kw], np.full(len(tw), psi_to), toep[:len(tw)])
        a1, R1 = _pivot_pose(pos[kn], yaw[kn], np.full(len(tw), -psi_hs), heel[:len(tw)])
        m = swing_profile(u)
        s0, s1, l0, l1 = xs[kw], xs[kn], lats[kw], lats[kn]
        sm = s0 + (s1 - s0) * m
        # the foot turns with the path it follows (blended into its stance yaws)
        yw = path.heading(sm) + (1.0 - m) * wrap(yaw[kw] - path.heading(s0)) + m * wrap(yaw[kn] - path.heading(s1))
        pw = psi_to * (1.0 - smoothstep(u / 0.45)) - psi_hs * smoothstep((u - 0.45) / 0.55)
        Rf = rot_z(yw) @ rot_y(pw)
        # the foot joint (the fastest point of the leg) moves along the path on the
        # swing profile, blended into its toe-off and heel-strike positions; the
        # ankle follows from the foot's rotation about it
        j0 = (a0 + np.einsum("nij,j->ni", R0, joint))[:, :2]
        j1 = (a1 + np.einsum("nij,j->ni", R1, joint))[:, :2]
        on_path = path(sm, l0 + (l1 - l0) * m)
        jw = on_path + (1.0 - m)[:, None] * (j0 - path(s0, l0)) + m[:, None] * (j1 - path(s1, l1))
        a = np.empty((len(tw), 3))
        a[:, :2] = jw - np.einsum("nij,j->ni", Rf, joint)[:, :2]
        a[:, 2] = a0[:, 2] + (a1[:, 2] - a0[:, 2]) * smoothstep(u)
        ankle[sw] = a
        foot_R[sw] = Rf
        toe[sw] = -psi_to * (1.0 - smoothstep(u / 0.3))
        swing_u[sw], swing_k[sw] = u, kw
    return ankle, foot_R, toe, swing_u, swing_k, in_stance


def pelvis_below(z_nom: np.ndarray, feasible: np.ndarray, width: int = 5,
                 sigma: float = 1.5) -> np.ndarray:
    """Smooth pelvis height (F,) at or below both ``z_nom (F,)`` and ``feasible (F,)``.

    The deficit ``z_nom - feasible`` (where a planted or landing leg could not
    reach its foot) is widened by ``width`` frames and smoothed (``sigma`` frames), so the
    pelvis dips only around double support and keeps the nominal height in
    mid-stance, where the stance knee is nearly straight.
    """
    deficit = np.maximum(z_nom - feasible, 0.0)
    soft = gaussian_filter1d(maximum_filter1d(deficit, width, mode="nearest"), sigma, mode="nearest")
    return np.minimum(z_nom - soft, feasible)


def _keys(times, key_t, key_v):
    """Monotone cubic through keyframes (duplicate times dropped), evaluated at times."""
    key_t = np.asarray(key_t, dtype=np.float64)
    key_v = np.asarray(key_v, dtype=np.float64)
    order = np.argsort(key_t, kind="stable")
    key_t, key_v = key_t[order], key_v[order]
    keep = np.concatenate([[True], np.diff(key_t) > 1e-6])
    f = PchipInterpolator(key_t[keep], key_v[keep], extrapolate=False)
    out = f(np.clip(times, key_t[keep][0], key_t[keep][-1]))
    return out, f


def walk_track(sk: Skeleton, cfg: MotionConfig, start: Stand, path_xy: np.ndarray,
               path_z: np.ndarray, speed: float, end_yaw: float | None = None,
               first_foot: int = 0, floor_fn=None, clearance_fn=None) -> tuple[Track, Stand]:
    """Walk from ``start`` along ``path_xy (P, 2)`` (floor heights ``path_z (P,)``).

    The path should start at the pelvis of ``start``.  Returns the track
    (frames at ``(k + 1) / fps``) and the standing state at its end, facing
    ``end_yaw`` (default: the path's end tangent).  ``floor_fn`` maps xy
    points (N, 2) to the floor height under them (NaN where unknown; default:
    the path's height), used for the swing-foot clearance over steps.
    ``clearance_fn`` maps xy points (N, 2) to the free distance around them
    (m); in passages narrower than a swinging arm the arm swing is damped.
    """
    fps = cfg.fps
    curve = PathCurve(path_xy, path_z)
    L = curve.length
    if L < 0.05:
        raise WalkError(f"walk: the path is only {L:.3f} m long; stand or turn instead")
    heading = heading_profile(curve, start.yaw, end_yaw)
    speed = min(float(speed), max_speed(cfg))
    fs = plan_footsteps(sk, cfg, curve, heading, speed, first_foot, floor_fn, start.feet)
    n = len(fs.T) - 1
    ds = 2.0 * double_support(cfg, speed) * fs.tau                   # (n+1,) double-support durations
    T_end = fs.T[n] + SETTLE
    F = int(np.ceil(T_end * fps))
    times = (np.arange(F) + 1) / fps                          # (F,)

    # ---- feet
    stances = {0: [], 1: []}
    h0 = float(heading(np.array([0.0]))[0])
    for f in (0, 1):
        steps = [i for i in range(1, n + 1) if fs.foot[i] == f]
        first_lift = (fs.T[steps[0] - 1] + ds[steps[0]]) if steps else np.inf
        rel = start.feet[f, :2] - curve.at(np.array([0.0]))[0]
        lat0 = float(-np.sin(h0) * rel[0] + np.cos(h0) * rel[1])     # the start foot beside the path
        stances[f].append((-np.inf, first_lift, start.feet[f], start.feet_yaw[f], 0.0,
                           fs.tau[steps[0]] if steps else 1.0, 0.0, lat0))
        for a, i in enumerate(steps):
            nxt = steps[a + 1] if a + 1 < len(steps) else None
            lift = fs.T[nxt - 1] + ds[nxt] if nxt is not None else np.inf
            stances[f].append((fs.T[i], lift, fs.pos[i], fs.yaw[i], fs.tau[i],
                               fs.tau[nxt] if nxt is not None else 1.0, fs.x[i], fs.lat[i]))
    feet = [foot_trajectory(sk, cfg, stances[f], times, f, FootJointPath(sk, curve, heading, f))
            for f in (0, 1)]
    ankle = np.stack([feet[0][0], feet[1][0]], axis=1)        # (F, 2, 3)
    foot_R = np.stack([feet[0][1], feet[1][1]], axis=1)       # (F, 2, 3, 3)
    toe = np.stack([feet[0][2], feet[1][2]], axis=1)          # (F, 2)

    # ---- pelvis keyframes
    x = fs.x
    kt = [0.0, fs.T[0]] + [fs.T[i] for i in range(1, n)] + [fs.T[n], T_end]
    kv = [0.0, 0.0] + [0.5 * (x[i - 1] + x[i]) for i in range(1, n)] + [L, L]
    s_t, s_f = _keys(times, kt, kv)
    v_t = np.nan_to_num(s_f.derivative()(np.clip(times, kt[0], kt[-1])))
    mid = np.array([fs.T[i - 1] + 0.5 * (ds[i] + fs.tau[i]) for i in range(1, n + 1)])
    stance_side = SIDE[1 - fs.foot[1:]]                       # (n,) the foot that stays down
    r = fs.ramp[1:]
    edge_t = [0.0, fs.T[0], fs.T[n], T_end]
    zeros4 = [0.0] * 4
    sway, _ = _keys(times, edge_t + list(mid), zeros4 + list(cfg.pelvis_sway * stance_side * r))
    strikes = np.array([fs.T[i] for i in range(1, n)])
    bob, _ = _keys(times, edge_t + list(mid) + list(strikes),
                   zeros4 + list(cfg.pelvis_bob * r) + list(-cfg.pelvis_bob * r[:-1]))
    obl, _ = _keys(times, edge_t + list(mid),
                   zeros4 + list(np.deg2rad(cfg.pelvis_obliquity_deg) * stance_side * r))
    rot, _ = _keys(times, edge_t + list(strikes),
                   zeros4 + list(-np.deg2rad(cfg.pelvis_rotation_deg) * SIDE[fs.foot[1:n]] * r[:-1]))
    amp = np.clip(v_t / 1.3, 0.0, 1.25)                       # (F,) gait intensity
    yaw = heading(s_t)
    yaw = gaussian_filter1d(np.concatenate([[yaw[0]] * 8, yaw]), cfg.yaw_smoothing * fps,
                            mode="nearest")[8:]
    tilt = np.deg2rad(3.0) * np.minimum(amp, 1.0)
    R = rot_z(yaw + rot) @ rot_x(obl) @ rot_y(tilt)           # (F, 3, 3)
    p = curve.at(s_t)
    c, sn = np.cos(yaw), np.sin(yaw)
    t = np.empty((F, 3))
    t[:, 0] = p[:, 0] - sn * sway
    t[:, 1] = p[:, 1] + c * sway
    z_nom = curve.floor(s_t) + standing_height(sk, cfg) - WALK_CROUCH * np.minimum(amp, 1.0) + bob

    # ---- pelvis height: lower where a leg cannot reach its foot
    d_max = np.array([distance_for_knee_angle(sk.rest[KNEES[f]] - sk.rest[HIPS[f]],
                                              sk.rest[ANKLES[f]] - sk.rest[KNEES[f]],
                                              np.array([MIN_KNEE_STANCE]))[0] for f in (0, 1)])
    feasible = np.full(F, np.inf)
    for f in (0, 1):
        o = np.einsum("tij,j->ti", R, sk.rest[HIPS[f]])       # (F, 3) hip offset, world
        hxy = t[:, :2] + o[:, :2] - ankle[:, f, :2]
        rad = np.sqrt(np.maximum(d_max[f] ** 2 - np.sum(hxy ** 2, -1), 1e-6))
        # a foot on the ground, or reaching for it in late swing (the knee extends),
        # holds the pelvis down; in early swing the knee flexes and lifts the foot
        # to its leg instead (see the swing height below)
        holds = feet[f][5] | (np.nan_to_num(feet[f][3], nan=0.0) > LATE_SWING)
        feasible = np.minimum(feasible, np.where(holds, ankle[:, f, 2] - o[:, 2] + rad, np.inf))
    t[:, 2] = pelvis_below(z_nom, feasible)

    # ---- swing height: the knee follows a flexion curve peaking at knee_swing_peak_deg
    k_pk = np.deg2rad(cfg.knee_swing_peak_deg)
    up = cfg.swing_peak_at
    for f in (0, 1):
        su, sid = feet[f][3], feet[f][4]
        sw = sid >= 0
        if not sw.any():
            continue
        u1 = sk.rest[KNEES[f]] - sk.rest[HIPS[f]]
        u2 = sk.rest[ANKLES[f]] - sk.rest[KNEES[f]]
        hip = t[sw] + np.einsum("tij,j->ti", R[sw], sk.rest[HIPS[f]])     # (S, 3)
        a = ankle[sw, f]
        horiz2 = np.sum((hip[:, :2] - a[:, :2]) ** 2, -1)
        k_base = knee_angle_for_distance(u1, u2, np.linalg.norm(hip - a, axis=-1))
        ids = sid[sw]
        first = np.concatenate([[True], ids[1:] != ids[:-1]])
        last = np.concatenate([ids[1:] != ids[:-1], [True]])
        k0 = np.repeat(k_base[first], np.diff(np.concatenate([np.flatnonzero(first), [len(ids)]])))
        k1 = np.repeat(k_base[last], np.diff(np.concatenate([np.flatnonzero(first), [len(ids)]])))
        u = su[sw]
        k_want = np.where(u < up, k0 + (k_pk - k0) * smoothstep(u / up),
                          k_pk + (k1 - k_pk) * smoothstep((u - up) / (1.0 - up)))
        k_want = np.maximum(k_want, k_base)
        d_want = distance_for_knee_angle(u1, u2, k_want)
        ok = d_want ** 2 > horiz2 + 1e-4
        z_want = hip[:, 2] - np.sqrt(np.where(ok, d_want ** 2 - horiz2, 1.0))
        a[:, 2] = np.where(ok, np.maximum(z_want, a[:, 2]), a[:, 2])
        # clearance of heel, toe and toe tip above the floor
        # heel, toe, toe tip and points just ahead of / behind the foot (a kerb's face
        # must be cleared before the toes are over it)
        pts = np.stack([sk.heel, sk.toe, sk.toe_tip, sk.toe_tip + np.array([LOOK_AHEAD, 0.0, 0.0]),
                        sk.heel - np.array([0.5 * LOOK_AHEAD, 0.0, 0.0])])  # (5, 3) foot frame
        wpts = a[:, None] + np.einsum("tij,kj->tki", foot_R[sw, f], pts)  # (S, 3, 3)
        floor = np.broadcast_to(curve.floor(s_t[sw])[:, None], wpts.shape[:2])
        if floor_fn is not None:
            under = np.asarray(floor_fn(wpts[..., :2].reshape(-1, 2)), dtype=np.float64).reshape(wpts.shape[:2])
            floor = np.where(np.isfinite(under), np.maximum(under, floor), floor)
        gap = (wpts[..., 2] - floor).min(1)
        win = smoothstep(u / 0.15) * smoothstep((1.0 - u) / 0.15)
        a[:, 2] += gaussian_filter1d(np.maximum(cfg.foot_clearance - gap, 0.0) * win, 1.0)
        ankle[sw, f] = a

    # ---- labels
    # locomotion: from the first heel rise (toe rocker before the first lift) to
    # the end of the last heel rocker, while some foot is off its flat anchor
    t_lo = max(0.0, fs.T[0] + ds[1] - 0.45 * fs.tau[1])
    t_hi = fs.T[n] + 0.12 * fs.tau[n]
    loco = (times >= t_lo) & (times < t_hi)
    states = np.where(loco, AnchorState.LOCOMOTION, AnchorState.IDLE).astype(np.int8)
    u_keys = np.concatenate([[0.0], np.cumsum(np.full(n, 0.5))])  # unwrapped phase at T[0..n]
    u_keys += (0.0 if fs.foot[1] == 0 else 0.5) - 0.5
    u = np.interp(times, fs.T, u_keys)
    # the phase runs on (at the first / last step's rate) from the first heel rise
    # before T[0] and through the last heel rocker after T[n]
    u = u + np.minimum(times - fs.T[0], 0.0) * 0.5 / fs.tau[1] + np.maximum(times - fs.T[n], 0.0) * 0.5 / fs.tau[n]
    phase = np.where(loco, np.mod(u, 1.0), 0.0).astype(np.float32)
    phase[phase >= 1.0] = 0.0
    contact = np.zeros((F, 4), bool)
    contact[:, 0], contact[:, 1] = feet[0][5], feet[1][5]

    # ---- upper body: arms swing against the legs
    A = np.deg2rad(cfg.arm_swing_deg) * amp
    if clearance_fn is not None:
        clear = np.asarray(clearance_fn(t[:, :2]), dtype=np.float64)
        clear = np.where(np.isfinite(clear), clear, 1.0)
        A = A * gaussian_filter1d(smoothstep((clear - ARM_CLEAR_MIN) / ARM_CLEAR_RANGE), 3.0)
    sh_l = -A * np.cos(2 * np.pi * u)
    sh_r = -sh_l
    e_walk = np.deg2rad(cfg.elbow_flexion_deg)
    a1 = np.minimum(amp, 1.0)
    el_l = ELBOW_REST + (e_walk - ELBOW_REST) * a1 + 0.5 * np.maximum(sh_l, 0.0)
    el_r = ELBOW_REST + (e_walk - ELBOW_REST) * a1 + 0.5 * np.maximum(sh_r, 0.0)
    local = upper_body(F, sh_l, sh_r, el_l, el_r, trunk_pitch=np.deg2rad(2.0) * a1,
                       trunk_yaw=-0.7 * rot)
    pole = np.stack([np.stack([np.cos(y), np.sin(y), np.zeros(F)], -1)
                     for y in (yaw_of(foot_R[:, 0]), yaw_of(foot_R[:, 1]))], axis=1)
    track = Track(t=t, R=R, ankle=ankle, foot_R=foot_R, toe=toe, pole=pole, local=local,
                  ik_weight=np.ones(F), states=states, phase=phase, contact=contact)
    end = Stand(np.stack([fs.pos[n - 1] if fs.foot[n - 1] == 0 else fs.pos[n],
                          fs.pos[n] if fs.foot[n] == 1 else fs.pos[n - 1]]),
                np.array([fs.yaw[n - 1], fs.yaw[n]])[[0, 1] if fs.foot[n - 1] == 0 else [1, 0]],
                float(heading(np.array([L]))[0]), float(curve.floor(L)))
    return track, end


def yaw_of(R: np.ndarray) -> np.ndarray:
    """(T, 3, 3) -> (T,) heading of the x axis."""
    return np.arctan2(R[:, 1, 0], R[:, 0, 0])
