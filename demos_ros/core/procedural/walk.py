"""Walking along a planned path: footsteps, phase-driven gait, planted stance feet.

Plan (all vectorised over frames).  :func:`walk_track` runs one small stage
function per part below; the stages pass typed results (:class:`WalkPlan`,
:class:`FootStances`, :class:`FootMotion`, :class:`PelvisPath`,
:class:`WalkLabels`) from one to the next.

1. **Footsteps** (:func:`plan_walk`, :func:`plan_footsteps`).  The path
   (world xy polyline, from the A* planner) is smoothed along its length
   (:class:`PathCurve`: no kinks at its vertices) and parameterised by arc
   length ``s``.  Step lengths follow the cadence law of :class:`MotionConfig` at
   the walking speed, ramped up over the first ``accel_steps`` steps and
   down over the last ones; the last step closes the feet side by side at
   the path end.  Footprint ``i`` (the ankle of a flat foot) lies at
   ``s = x_i`` offset sideways by half the step width, turned to the
   heading there.  The heading follows the path tangent and blends into the
   start yaw (first 0.8 m) and the requested end yaw (last 1.2 m; on short
   paths half and 0.6 of the path).  A start (end) yaw more than
   ``turn_on_spot_deg`` off the tangent is not blended: the body turns on
   the spot first (last, e.g. to face away from a seat: it stops
   ``turn_end_back`` short and steps back onto the path end while turning;
   :func:`demos_ros.core.procedural.turn.turn_on_spot`) and walks forwards.
2. **Timing** (:func:`plan_footsteps`, :func:`walk_labels`).  Step ``i``
   lasts ``tau_i = 60 / cadence``; its swing foot lifts
   ``2 * double_support * tau_i`` after the previous heel strike and lands
   at ``T_i``; a step whose foot would swing faster than ``max_joint_step``
   per frame (the outer foot of a tight turn) is slowed.  Phase: 0 at each
   left heel strike, 0.5 at each right one, linear in between (one cycle
   per stride).
3. **Feet** (:func:`foot_stances`, :func:`foot_trajectory`,
   :func:`swing_ankles`).  In stance a foot is fixed on its footprint; it
   rolls over the heel after heel strike and over the toes from terminal
   stance (``HEEL_OFF``) into toe-off, faster and faster (the pivot points
   stay on the floor, the toes stay flat), so stance feet do not slide.  In
   swing the foot joint follows the path (beside it, as its footprints do;
   in a turn it goes round the corner instead of cutting it) with a smooth
   speed profile (:func:`swing_profile`: front-loaded where the joint-step
   cap leaves room, so the foot is nearly there in late swing and the leg
   reaches forward before landing; flat-topped at the cap) from its
   toe-off to its heel-strike position; the foot pitch runs on through
   toe-off, levels out in mid-swing and lifts the toes for heel strike
   (:func:`swing_pitch`); the ankle follows,
   lifted so that the knee reaches ``knee_swing_peak_deg`` early in swing,
   and raised further where the toe or heel would come closer than
   ``foot_clearance`` to the floor (less and less as it lands).
4. **Pelvis** (:func:`pelvis_path`, :func:`pelvis_height`).  Arc length of
   the pelvis interpolated (monotone cubic) through the points
   ``PELVIS_LEAD`` of the way from the trailing to the leading foot at heel
   strikes; lateral sway towards the stance foot (more when walking
   slowly), obliquity and axial rotation as keyframes of the step events;
   yaw = heading smoothed in time.  The height follows from the legs: the
   leg of the last heel strike holds it where its knee has the stance
   profile of :func:`stance_knee_profile`, every other leg on the ground or
   reaching for it keeps it within reach (the trailing knee bending into
   toe-off), so the pelvis is high in mid-stance and low in double support.
   Then the heel rises with the knee (:func:`preswing_heel_rise`): over each
   toe rocker the foot pitches about its planted toes so that the trailing
   knee, past its mid-stance minimum, flexes on into toe-off instead of
   straightening again as the pelvis rises out of double support.
5. **Upper body** (:func:`arm_swing`): the arms swing against the legs
   (less in narrow passages), elbows flexing forward; the shoulder line
   counter-rotates against the pelvis, the head keeps to the heading.
6. **Legs** are solved by the caller with two-link IK (:mod:`.pose`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from demos_ros.core.constants import FPS
from demos_ros.core.polyline import arc_lengths, point_at, resample
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.ik import distance_for_knee_angle, distance_for_line_angle, knee_angle_for_distance
from demos_ros.core.procedural.skeleton import ANKLES, HIPS, KNEES, L_ANKLE, TOES, Skeleton, rot_x, rot_y, rot_z
from demos_ros.core.procedural.stand import ELBOW_REST, Stand, smoothstep, standing_height, wrap
from demos_ros.core.procedural.style import GaitStyle, neutral_style
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.turn import turn_on_spot
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.rotations import yaw_of_matrix
from demos_ros.core.states.anchor_state import AnchorState

SIDE = np.array([1.0, -1.0])    # lateral sign of the left / right foot
PREP = 0.25                     # s, weight shift before the first step
SETTLE = 0.3                    # s, after the closing step
MIN_KNEE_STANCE = np.deg2rad(3.0)   # smallest knee line angle (hip-knee vs knee-ankle) of a holding leg
WALK_KNEE = np.deg2rad(2.0)         # knee line angle of the pelvis's highest walking height
ARM_CLEAR_MIN = 0.28            # m, free space around the pelvis below which the arms do not swing
ARM_CLEAR_RANGE = 0.12          # m, ... and above ARM_CLEAR_MIN + this they swing fully
LOOK_AHEAD = 0.08               # m, the swing clears the floor this far ahead of the toes
STEP_SLOWDOWN = 4.0             # step duration grows by this per metre of height change
LATE_SWING = 0.6                # share of the swing after which the swinging leg reaches for the floor
SWING_RAMP = 0.12               # share of the swing spent accelerating (and decelerating) the foot at the cap
SWING_RISE_MAX = 0.2            # ... its acceleration share where the joint-step cap leaves room
SWING_DECAY_MAX = 0.25          # ... and its deceleration share (0.4 had the foot arrive early and wait ahead of the hip)
PELVIS_LEAD = 0.47              # at a heel strike the pelvis is this share of the step past the trailing foot
TURN_SLOWDOWN = 0.15            # a step turning by a rad lasts this share longer (hands on the outer arc)
STEP_CAP_MARGIN = 0.99          # a step is slowed when its foot joint would pass this share of max_joint_step
                                # (the hands and knees, swinging round a tight turn, move nearly as fast)
SHAPE_MARGIN = 0.8              # a front-loaded swing keeps its foot joint under this share of max_joint_step
                                # (the knee, swinging round a turn, then moves nearly as fast as the foot)
KNEE_EXTENDED_AT = 0.9          # share of the swing by which the swing knee has re-extended
MIDSTANCE = 0.7                 # share of a step (own heel strike to the other's) at mid-stance (35 % of the cycle)
SWAY_TRAVEL_TAN = float(np.tan(np.deg2rad(15.0)))   # the sway turns the pelvis's travel at most this far off the path
HEEL_OFF = 0.4                  # the heel rises this share of a step before the other heel strikes (terminal stance)
PITCH_CARRY = 0.3               # share of the swing over which the toe-off pitch rate dies out
PITCH_OVERSHOOT = np.deg2rad(5.0)   # the foot pitches at most this much beyond toe_off_pitch_deg after toe-off
PRESWING_PITCH_MAX = np.deg2rad(110.0)  # steepest foot pitch searched in the toe rocker (keeps the knee flexing)
PRESWING_EXTRA = np.deg2rad(4.0)        # ... and at most this much steeper than the planned roll
PRESWING_GRID = 221                     # pitch candidates searched for it
PRESWING_HIP_SMOOTH = 1.0              # frames, gaussian of the pelvis height the heel rise follows (not its kinks)
PRESWING_RATE_FRAMES = 3.0             # frames, the pitch rate at toe-off carries on, fading over about this
PRESWING_CARRY = 0.4                    # share of the swing over which the extra pitch at toe-off dies out
CLEARANCE_FADE = 0.4            # the heel comes down to the floor over this last share of the swing
DENSE = 0.02                    # m, spacing of the smoothed path of :class:`PathCurve`


class WalkError(ValueError):
    """A walk cannot be built from these inputs (e.g. a path with fewer than 2 points)."""


@dataclass(frozen=True)
class Footsteps:
    """Planned steps: step i (1..n) lands foot ``foot[i]`` at ``T[i]`` on ``pos[i]``."""

    foot: np.ndarray     # (n+1,) int: 0 left / 1 right (index 0 unused)
    T: np.ndarray        # (n+1,) s heel-strike times; T[0] = start of the first step
    tau: np.ndarray      # (n+1,) s step durations (tau[0] unused)
    pos: np.ndarray      # (n+1, 3) world flat-foot ankle of each footprint (pos[0]: at s = 0)
    yaw: np.ndarray      # (n+1,) footprint yaws
    x: np.ndarray        # (n+1,) arc length of each footprint along the path (x[0] = 0)
    ramp: np.ndarray     # (n+1,) step-length ramp factor in (0, 1] (ramp[0] = 0)
    lat: np.ndarray      # (n+1,) lateral offset of each footprint from the path (left +)
    shape: np.ndarray    # (n+1,) swing_profile shape of each step (0: at the joint-step cap)


class PathCurve:
    """Arc-length parameterised, smoothed polyline with floor heights and tangent yaw.

    The path ``xy (P, 2)`` is resampled every ``DENSE`` m and smoothed along
    its length with a gaussian of ``smoothing`` m (ends extended by odd
    reflection, so the end points stay and straight ends stay straight): the
    pelvis follows it without a kink of its direction at the planner's
    vertices.  Floor heights ``z (P,)`` are carried along unsmoothed.  Arc
    lengths, points and heights come from :mod:`demos_ros.core.polyline`
    (``np.interp`` between the dense points).
    """

    def __init__(self, xy: np.ndarray, z: np.ndarray, smoothing: float = 0.1):
        xy = np.asarray(xy, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[0] < 2 or xy.shape[1] != 2:
            raise WalkError(f"walk: the path must be (P >= 2, 2) points, got {xy.shape}")
        if z.shape != xy.shape[:1]:
            raise WalkError(f"walk: the path heights must be ({xy.shape[0]},), one per point, got {z.shape}")
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        keep = np.concatenate([[True], seg > 1e-6])
        xy, z = xy[keep], z[keep]                           # (P', 2), (P',) without repeated points
        if len(xy) >= 2 and smoothing > 0:
            dense = resample(np.concatenate([xy, z[:, None]], 1), DENSE)           # (N, 3) xy + floor
            sig = smoothing / DENSE
            pad = min(int(np.ceil(4.0 * sig)), len(dense) - 1)
            ext = np.pad(dense[:, :2], ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
            xy = gaussian_filter1d(ext, sig, axis=0, mode="nearest")[pad:len(ext) - pad]   # (N, 2)
            z = dense[:, 2]
        self.xy, self.z = xy, z                              # (N, 2), (N,)
        self.s = arc_lengths(self.xy)                       # (N,)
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
        return point_at(self.xy, s, self.s)

    def floor(self, s: np.ndarray) -> np.ndarray:
        """(N,) floor height at arc lengths (N,)."""
        return point_at(self.z[:, None], s, self.s)[:, 0]

    def tangent_yaw(self, s: np.ndarray) -> np.ndarray:
        """(N,) unwrapped path tangent yaw, smoothed over ~0.1 m, at arc lengths (N,)."""
        return np.interp(s, self._sg, self._yaw)


def heading_profile(curve: PathCurve, yaw0: float, yaw1: float | None) -> Callable[[np.ndarray], np.ndarray]:
    """Heading h(s) ((N,) arc lengths -> (N,) yaw): path tangent, blended into ``yaw0`` at the
    start and ``yaw1`` at the end (none: the tangent)."""
    L = curve.length
    D0 = min(0.5, 0.5 * L)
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
    p = curve.at(xs.ravel()).reshape(*xs.shape, 2)                                  # (n+1, K, 2)
    px = p[..., :1] + c * along - s * lat[:, None, None]                            # (n+1, K, 6) sole points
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
                   first_foot: int, floor_fn=None, start_feet=None, style: GaitStyle | None = None) -> Footsteps:
    """Footstep positions and heel-strike times along ``curve`` (see the module doc).

    ``heading``: h(s) of :func:`heading_profile`; ``first_foot``: the foot of
    step 1 (0 left, 1 right); ``floor_fn`` maps xy points (N, 2) to floor
    heights (N,) (NaN where unknown): footprints are moved off floor edges
    and rest on the highest floor under them; ``start_feet (2, 3)``: the
    ankles of the standing start (left, right), from which the first steps
    up or down are measured; ``style``: the walker's stride scale, left/right
    step-time asymmetry and step-to-step noise (default: none).

    The steps are shortened by a common factor so that a whole number of them
    fits the path; their durations shrink by the same factor, so the steady
    steps walk at the requested speed.
    """
    style = neutral_style() if style is None else style
    L = curve.length
    # dynamic similarity: lengths scale with the leg, times with its square root
    leg = sk.leg_length / cfg.reference_leg_length
    ell = leg * float(cfg.step_length(speed / np.sqrt(leg))) * style.stride_scale
    A = cfg.accel_steps
    for n in range(2, 400):                                   # fewest steps not longer than ell
        i = np.arange(1, n)                                   # moving steps 1..n-1
        r = np.minimum(1.0, np.minimum(i + 0.5, n - i + 0.5) / (A + 1))   # (n-1,) ramp
        tot = ell * r.sum()
        if tot >= L:
            break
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
    k = style.stride_scale * L / tot                          # steps (and their times) scaled by this
    tau = k * np.sqrt(leg) * (60.0 - b * ell_i / (k * leg)) / a   # s per step (cadence law, scaled)
    tau[1:] *= (1.0 + style.step_time_asymmetry * SIDE[foot[1:]]) * style.step_noise(n, L)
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
    tau = np.maximum(tau, travel * SWING_PEAK_FACTOR / (swing_share * STEP_CAP_MARGIN * cfg.max_joint_step * FPS))
    # the hands swing round a turn on a wider arc than the feet: turning steps are a little slower
    turn = np.abs(wrap(np.diff(yaw, prepend=yaw[:1])))                              # (n+1,) rad per step
    tau = tau * (1.0 + TURN_SLOWDOWN * turn)
    # the swing is as front-loaded as SHAPE_MARGIN of the cap allows (shape 0 near the cap)
    shape = shape_for_peak(SHAPE_MARGIN * swing_share * tau * cfg.max_joint_step * FPS / np.maximum(travel, 1e-9))
    T = PREP + np.cumsum(tau)                                 # (n+1,), T[0] = PREP
    return Footsteps(foot, T, tau, pos, yaw, x, ramp, lat, shape)


def _ramp_area(x: np.ndarray) -> np.ndarray:
    """Integral of smoothstep from 0 to ``x`` in [0, 1] (1/2 at 1)."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 - 0.5 * x ** 4


def swing_ramps(shape) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration and deceleration shares of the swing for ``shape`` in [0, 1] (scalar or array)."""
    q = np.clip(np.asarray(shape, dtype=np.float64), 0.0, 1.0)
    return SWING_RAMP + (SWING_RISE_MAX - SWING_RAMP) * q, SWING_RAMP + (SWING_DECAY_MAX - SWING_RAMP) * q


def swing_peak_factor(shape) -> np.ndarray:
    """Peak / mean horizontal swing-foot speed of :func:`swing_profile` with ``shape``."""
    a, d = swing_ramps(shape)
    return 1.0 / (1.0 - 0.5 * (a + d))


def shape_for_peak(factor) -> np.ndarray:
    """The most front-loaded ``shape`` in [0, 1] whose peak factor is at most ``factor`` (array)."""
    excess = 2.0 * (1.0 - 1.0 / np.maximum(np.asarray(factor, dtype=np.float64), 1e-9)) - 2.0 * SWING_RAMP
    return np.clip(excess / ((SWING_RISE_MAX - SWING_RAMP) + (SWING_DECAY_MAX - SWING_RAMP)), 0.0, 1.0)


#: peak / mean horizontal swing-foot speed of :func:`swing_profile` at the joint-step cap (shape 0)
SWING_PEAK_FACTOR = float(swing_peak_factor(0.0))


def swing_profile(u: np.ndarray, shape=0.0) -> np.ndarray:
    """Horizontal progress 0 -> 1 of a swinging foot over swing time u in [0, 1].

    The speed rises (smoothstep) over the first ``a`` of the swing, stays flat,
    and falls over the last ``d`` (:func:`swing_ramps`): zero at lift-off and
    heel strike.  ``shape`` 0 (both ramps ``SWING_RAMP``) has the lowest peak,
    only ``SWING_PEAK_FACTOR`` above the mean (a minimum-jerk profile peaks at
    1.9x), for steps at the joint-step cap; up to 1 the ramps lengthen, most
    the deceleration, so the foot is nearly at its footprint in late swing and
    the leg reaches forward before it lands, as people's do.
    """
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    a, d = swing_ramps(shape)
    p = (a * _ramp_area(u / a) + np.clip(np.minimum(u, 1.0 - d) - a, 0.0, None)
         + d * (0.5 - _ramp_area((1.0 - u) / d)) * (u > 1.0 - d))
    return np.where(u >= 1.0, 1.0, np.minimum(p / (1.0 - 0.5 * (a + d)), 1.0))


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
    peak = 2.0 * vs / (1.0 - 2.0 * double_support(cfg, vs)) * SWING_PEAK_FACTOR / FPS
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


@dataclass(frozen=True)
class FootStances:
    """The stances of one foot in time order: stance k stands on footprint ``pos[k]``
    from heel strike ``land[k]`` to toe-off ``lift[k]``; the foot swings in between."""

    land: np.ndarray      # (K,) s heel strike (-inf for a foot already standing)
    lift: np.ndarray      # (K,) s toe-off (inf for a foot that stays)
    pos: np.ndarray       # (K, 3) world flat-foot ankle on the footprint
    yaw: np.ndarray       # (K,) footprint yaw
    tau_land: np.ndarray  # (K,) s duration of the step that lands here (0 for the standing start)
    tau_lift: np.ndarray  # (K,) s duration of the step that lifts off here (1 where none does)
    heel_off: np.ndarray  # (K,) s the heel starts to rise (the toe rocker; inf for a foot that stays)
    x: np.ndarray         # (K,) arc length of the footprint along the path
    lat: np.ndarray       # (K,) lateral offset of the footprint from the path (left +)
    shape: np.ndarray     # (K,) swing_profile shape of the step that lands here (0 for the start)


@dataclass(frozen=True)
class FootMotion:
    """One foot over the frames of a walk (:func:`foot_trajectory`)."""

    ankle: np.ndarray     # (F, 3) world ankle (before the swing lift of :func:`swing_ankles`)
    foot_R: np.ndarray    # (F, 3, 3) world foot orientation
    toe: np.ndarray       # (F,) toe-joint pitch (rad, negative = toes bent up)
    swing_u: np.ndarray   # (F,) share of the swing done, in [0, 1] (NaN in stance)
    swing_k: np.ndarray   # (F,) int stance the swing leaves (-1 in stance)
    contact: np.ndarray   # (F,) bool foot in stance (on its footprint)


def foot_trajectory(sk: Skeleton, cfg: MotionConfig, stances: FootStances, times: np.ndarray,
                    side: int, path: FootJointPath) -> FootMotion:
    """One foot (``side`` 0 left, 1 right) over ``times (F,)``, from its ``stances``.

    In stance the foot rolls over the heel after ``land`` and over the toes
    before ``lift``; in swing its foot joint follows ``path``.
    """
    Tn = len(times)
    joint = sk.rest[TOES[side]] - sk.rest[ANKLES[side]]         # (3,) foot joint from the ankle, foot frame
    land, lift, pos, yaw = stances.land, stances.lift, stances.pos, stances.yaw
    xs, lats = stances.x, stances.lat
    hr = 0.12 * stances.tau_land                                # (K,) heel-rocker durations
    fin = np.isfinite(lift) & np.isfinite(stances.heel_off)
    span = np.where(fin, lift, 1.0) - np.where(fin, land, 0.0)
    tr = np.where(fin, np.minimum(np.where(fin, lift - np.where(fin, stances.heel_off, 0.0), 1.0), 0.6 * span),
                  0.45)                                         # (K,) toe-rocker durations
    psi_to = np.deg2rad(cfg.toe_off_pitch_deg)
    psi_hs = np.deg2rad(cfg.heel_strike_pitch_deg)
    k = np.clip(np.searchsorted(land, times, side="right") - 1, 0, len(land) - 1)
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
    pitch[toe_ph] = psi_to * u_t[toe_ph] ** 2         # the heel rises faster and faster into toe-off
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
        kn = np.minimum(kw + 1, len(land) - 1)
        u = np.clip((tw - lift[kw]) / (land[kn] - lift[kw]), 0.0, 1.0)
        a0, R0 = _pivot_pose(pos[kw], yaw[kw], np.full(len(tw), psi_to), toep[:len(tw)])
        a1, R1 = _pivot_pose(pos[kn], yaw[kn], np.full(len(tw), -psi_hs), heel[:len(tw)])
        m = swing_profile(u, stances.shape[kn])
        s0, s1, l0, l1 = xs[kw], xs[kn], lats[kw], lats[kn]
        sm = s0 + (s1 - s0) * m
        # the foot turns with the path it follows (blended into its stance yaws)
        yw = path.heading(sm) + (1.0 - m) * wrap(yaw[kw] - path.heading(s0)) + m * wrap(yaw[kn] - path.heading(s1))
        # the foot pitch goes on rising through toe-off at its toe-rocker rate, then the
        # ankle stays near neutral: the foot follows the shank (toes down while the knee
        # is bent, level as it extends) and lifts its toes for heel strike
        rate = 2.0 * psi_to * (land[kn] - lift[kw]) / np.maximum(tr[kw], 1e-3)     # d pitch / du at toe-off
        bump = u * (1.0 - np.minimum(u, PITCH_CARRY) / PITCH_CARRY) ** 2
        pw = swing_pitch(u, psi_to, psi_hs) + np.minimum(rate, PITCH_OVERSHOOT / (PITCH_CARRY * 4.0 / 27.0)) * bump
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
    return FootMotion(ankle, foot_R, toe, swing_u, swing_k, in_stance)


def swing_pitch(u: np.ndarray, psi_to: float, psi_hs: float) -> np.ndarray:
    """(N,) rad, foot pitch (heel up +) over the swing ``u (N,)``: ``psi_to`` at toe-off, level
    by the knee's peak, ``-psi_hs`` from late swing to heel strike.  (Toes pointing down in
    mid-swing, as a neutral ankle under a bent knee would, make the clearance lift the
    ankle and swing the knee faster than the joint-step bound allows.)"""
    keys_u = np.array([0.0, 0.4, 0.7, 0.85, 1.0])
    keys_p = np.array([psi_to, 0.0, 0.0, -psi_hs, -psi_hs])
    return PchipInterpolator(keys_u, keys_p)(np.clip(u, 0.0, 1.0))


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


@dataclass(frozen=True)
class WalkPlan:
    """Where and when a walk steps, on the frame clock (the first stage of :func:`walk_track`)."""

    curve: PathCurve
    heading: Callable[[np.ndarray], np.ndarray]  # h(s): (N,) arc lengths -> (N,) body yaw
    speed: float            # m/s, the requested speed clamped to :func:`max_speed`
    steps: Footsteps        # n steps (:func:`plan_footsteps`)
    ds: np.ndarray          # (n+1,) s from the heel strike before step i to its toe-off
    T_end: float            # s, end of the walk: last heel strike + SETTLE
    times: np.ndarray       # (F,) s frame times (k + 1) / fps

    @property
    def n(self) -> int:
        """Number of steps."""
        return len(self.steps.T) - 1


@dataclass(frozen=True)
class PelvisPath:
    """The pelvis along the walk before its height is fitted to the legs (:func:`pelvis_path`)."""

    s: np.ndarray       # (F,) arc length along the path
    xy: np.ndarray      # (F, 2) world position, swaying towards the stance foot
    z_nom: np.ndarray   # (F,) highest height: floor + standing height (+ straighter legs while walking)
    R: np.ndarray       # (F, 3, 3) world orientation (yaw + axial rotation, obliquity, tilt)
    yaw: np.ndarray     # (F,) heading, smoothed in time
    rot: np.ndarray     # (F,) rad, axial rotation (left +)
    amp: np.ndarray     # (F,) gait intensity: 1 at 1.3 m/s, clipped to [0, 1.25]


@dataclass(frozen=True)
class WalkLabels:
    """Ground-truth labels of a walk (:func:`walk_labels`)."""

    states: np.ndarray   # (F,) int8 AnchorState: LOCOMOTION while stepping, IDLE otherwise
    phase: np.ndarray    # (F,) float32 locomotion phase in [0, 1), 0 outside locomotion
    cycles: np.ndarray   # (F,) unwrapped phase (gait cycles), which also drives the arm swing
    contact: np.ndarray  # (F, 4) bool planned anchors: left foot, right foot, gluteus, back


def plan_walk(sk: Skeleton, cfg: MotionConfig, start: Stand, curve: PathCurve, speed: float,
              end_yaw: float | None, first_foot: int, floor_fn=None, style: GaitStyle | None = None) -> WalkPlan:
    """Stage 1: heading profile, footsteps (:func:`plan_footsteps`) and the frame clock."""
    heading = heading_profile(curve, start.yaw, end_yaw)
    speed = min(float(speed), max_speed(cfg))
    fs = plan_footsteps(sk, cfg, curve, heading, speed, first_foot, floor_fn, start.feet, style)
    ds = 2.0 * double_support(cfg, speed) * fs.tau                   # (n+1,)
    T_end = fs.T[-1] + SETTLE
    F = int(np.ceil(T_end * FPS))
    times = (np.arange(F) + 1) / FPS                            # (F,)
    return WalkPlan(curve, heading, speed, fs, ds, T_end, times)


def foot_stances(plan: WalkPlan, start: Stand, side: int) -> FootStances:
    """Stage 2a: the stances of foot ``side``: the standing start, then each of its footprints."""
    fs, ds, n = plan.steps, plan.ds, plan.n
    steps = [i for i in range(1, n + 1) if fs.foot[i] == side]
    h0 = float(plan.heading(np.array([0.0]))[0])
    first_lift = (fs.T[steps[0] - 1] + ds[steps[0]]) if steps else np.inf
    rel = start.feet[side, :2] - plan.curve.at(np.array([0.0]))[0]
    lat0 = float(-np.sin(h0) * rel[0] + np.cos(h0) * rel[1])          # the start foot beside the path
    def heel_off(nxt):                 # terminal stance: HEEL_OFF of a step before the other foot strikes
        return fs.T[nxt - 1] - HEEL_OFF * fs.tau[nxt - 1] if nxt > 1 else fs.T[0] + ds[nxt] - 0.45 * fs.tau[nxt]
    rows = [(-np.inf, first_lift, start.feet[side], start.feet_yaw[side], 0.0,
             fs.tau[steps[0]] if steps else 1.0, 0.0, lat0, 0.0, heel_off(steps[0]) if steps else np.inf)]
    for a, i in enumerate(steps):
        nxt = steps[a + 1] if a + 1 < len(steps) else None
        lift = fs.T[nxt - 1] + ds[nxt] if nxt is not None else np.inf
        rows.append((fs.T[i], lift, fs.pos[i], fs.yaw[i], fs.tau[i],
                     fs.tau[nxt] if nxt is not None else 1.0, fs.x[i], fs.lat[i], fs.shape[i],
                     heel_off(nxt) if nxt is not None else np.inf))
    land, lift, pos, yaw, tau_land, tau_lift, x, lat, shape, off = (np.array(col) for col in zip(*rows))
    return FootStances(land=land, lift=lift, pos=pos, yaw=yaw, tau_land=tau_land, tau_lift=tau_lift,
                       heel_off=off, x=x, lat=lat, shape=shape)


def sway_amplitude(cfg: MotionConfig, speed: float, style: GaitStyle | None = None) -> float:
    """m, lateral pelvis sway amplitude at ``speed``: ``pelvis_sway`` at 1.3 m/s, more when slower."""
    scale = 1.0 if style is None else style.sway_scale
    return cfg.pelvis_sway * scale * (1.3 / max(float(speed), 0.5)) ** cfg.pelvis_sway_exponent


def sway_keys(cfg: MotionConfig, speed: float, tau: np.ndarray, style: GaitStyle | None = None) -> np.ndarray:
    """(n,) m, sway amplitude at the mid-swing of each step of duration ``tau (n,)`` s:
    :func:`sway_amplitude`, at most ``SWAY_TRAVEL_TAN * speed * tau / 3``.  The sway crosses
    from one side to the other in a step (a monotone cubic between its keys: lateral speed up
    to 3 A / tau), so the cap keeps the pelvis's direction of travel within
    atan(``SWAY_TRAVEL_TAN``) of the path.  Slow walkers still sway more than fast ones, but
    do not walk crabwise: uncapped, a 0.5 m/s walk swayed its travel up to 24 deg to either side
    (capped: 17 deg, the forward speed dipping within a step)."""
    cap = SWAY_TRAVEL_TAN * float(speed) * np.asarray(tau, dtype=np.float64) / 3.0
    return np.minimum(sway_amplitude(cfg, speed, style), cap)


def pelvis_path(sk: Skeleton, cfg: MotionConfig, plan: WalkPlan, style: GaitStyle | None = None) -> PelvisPath:
    """Stage 3: the pelvis keyframed on the step events (see the module doc, 4.)."""
    fs, ds, n, times, curve = plan.steps, plan.ds, plan.n, plan.times, plan.curve
    L, T_end, F = curve.length, plan.T_end, len(plan.times)
    x = fs.x
    kt = [0.0, fs.T[0]] + [fs.T[i] for i in range(1, n)] + [fs.T[n], T_end]
    kv = [0.0, 0.0] + [(1.0 - PELVIS_LEAD) * x[i - 1] + PELVIS_LEAD * x[i] for i in range(1, n)] + [L, L]
    s_t, s_f = _keys(times, kt, kv)
    v_t = np.nan_to_num(s_f.derivative()(np.clip(times, kt[0], kt[-1])))     # (F,) m/s
    mid = np.array([fs.T[i - 1] + 0.5 * (ds[i] + fs.tau[i]) for i in range(1, n + 1)])  # (n,) mid-swing
    stance_side = SIDE[1 - fs.foot[1:]]                       # (n,) the foot that stays down
    r = fs.ramp[1:]
    edge_t = [0.0, fs.T[0], fs.T[n], T_end]
    zeros4 = [0.0] * 4
    sway, _ = _keys(times, edge_t + list(mid), zeros4 + list(sway_keys(cfg, plan.speed, fs.tau[1:n + 1], style) * stance_side * r))
    strikes = np.array([fs.T[i] for i in range(1, n)])       # (n-1,)
    obl, _ = _keys(times, edge_t + list(mid),
                   zeros4 + list(np.deg2rad(cfg.pelvis_obliquity_deg) * stance_side * r))
    rot, _ = _keys(times, edge_t + list(strikes),
                   zeros4 + list(-np.deg2rad(cfg.pelvis_rotation_deg) * SIDE[fs.foot[1:n]] * r[:-1]))
    amp = np.clip(v_t / 1.3, 0.0, 1.25)                       # (F,) gait intensity
    yaw = plan.heading(s_t)
    yaw = gaussian_filter1d(np.concatenate([[yaw[0]] * 8, yaw]), cfg.yaw_smoothing * FPS,
                            mode="nearest")[8:]
    tilt = np.deg2rad(3.0) * np.minimum(amp, 1.0)
    R = rot_z(yaw + rot) @ rot_x(obl) @ rot_y(tilt)           # (F, 3, 3)
    p = curve.at(s_t)                                         # (F, 2)
    c, sn = np.cos(yaw), np.sin(yaw)
    xy = np.empty((F, 2))
    xy[:, 0] = p[:, 0] - sn * sway
    xy[:, 1] = p[:, 1] + c * sway
    # walking, the legs straighten beyond the standing knee (knee_stand_deg) when they can
    u1, u2 = sk.rest[KNEES[0]] - sk.rest[HIPS[0]], sk.rest[ANKLES[0]] - sk.rest[KNEES[0]]
    rise = (distance_for_line_angle(u1, u2, np.array([WALK_KNEE]))[0]
            - distance_for_knee_angle(u1, u2, np.array([np.deg2rad(cfg.knee_stand_deg)]))[0])
    z_nom = curve.floor(s_t) + standing_height(sk, cfg) + rise * smoothstep(amp / 0.3)
    return PelvisPath(s_t, xy, z_nom, R, yaw, rot, amp)


def stance_knee_profile(cfg: MotionConfig, w: np.ndarray) -> np.ndarray:
    """(N,) rad, planned knee line angle of the leading stance leg over ``w (N,)`` in [0, 1]:
    the share of the step from its own heel strike (0 % of its cycle) to the other
    foot's (50 %): ``knee_heel_strike_deg``, the loading-response peak
    ``knee_loading_deg`` at ``knee_loading_at``, ``knee_midstance_deg`` at 35 %
    (``MIDSTANCE``; later the leg is only kept within reach while its heel rises)."""
    keys_w = np.array([0.0, 2.0 * cfg.knee_loading_at, MIDSTANCE])
    keys_k = np.deg2rad([cfg.knee_heel_strike_deg, cfg.knee_loading_deg, cfg.knee_midstance_deg])
    return PchipInterpolator(keys_w, keys_k)(np.clip(w, 0.0, MIDSTANCE))


def leading_share(plan: WalkPlan, side: int) -> np.ndarray:
    """(F,) share of the current step since foot ``side`` struck (NaN where the other foot
    struck last, before the first step and after the closing step's strike)."""
    fs, n, times = plan.steps, plan.n, plan.times
    i = np.searchsorted(fs.T[1:n], times, side="right")       # (F,) strikes of steps 1..n-1 so far
    ok = (i >= 1) & (i <= n - 1)
    i = np.clip(i, 1, n - 1)
    w = (times - fs.T[i]) / (fs.T[i + 1] - fs.T[i])
    return np.where(ok & (fs.foot[i] == side), w, np.nan)


def preswing_share(plan: WalkPlan, side: int) -> np.ndarray:
    """(F,) share of the pre-swing of foot ``side`` done (from the other foot's heel strike to
    its own toe-off), NaN outside it."""
    fs, times = plan.steps, plan.times
    i = np.clip(np.searchsorted(fs.T, times, side="right"), 1, plan.n)   # (F,) the step under way
    w = (times - fs.T[i - 1]) / np.maximum(plan.ds[i], 1e-6)
    return np.where((fs.foot[i] == side) & (times >= fs.T[i - 1]) & (w < 1.0), w, np.nan)


def pelvis_height(sk: Skeleton, cfg: MotionConfig, plan: WalkPlan, pelvis: PelvisPath,
                  feet: tuple[FootMotion, FootMotion]) -> np.ndarray:
    """Stage 4: (F,) pelvis height, held by the legs.

    The leg of the last heel strike holds the pelvis where its knee has the
    flexion of :func:`stance_knee_profile` (nearly straight at heel strike,
    the loading-response wave, straight at mid-stance), so the pelvis is low
    in double support and high in mid-stance.  Every other foot on the ground,
    or reaching for it in late swing, keeps the pelvis within reach of it
    (knee bent at least ``MIN_KNEE_STANCE``, and in pre-swing, from the other
    heel strike to toe-off, increasingly up to ``knee_preswing_deg``).  Never above standing height
    (``pelvis.z_nom``); smoothed, then brought within reach again by :func:`pelvis_below` (a
    smooth dip, not a clip: a clip leaves a kink that the head shows as jerk).
    """
    profile = np.full(len(pelvis.z_nom), np.inf)               # (F,)
    reach = np.full(len(pelvis.z_nom), np.inf)
    for f in (0, 1):
        u1, u2 = sk.rest[KNEES[f]] - sk.rest[HIPS[f]], sk.rest[ANKLES[f]] - sk.rest[KNEES[f]]
        o = np.einsum("tij,j->ti", pelvis.R, sk.rest[HIPS[f]])   # (F, 3) hip offset, world
        horiz2 = np.sum((pelvis.xy + o[:, :2] - feet[f].ankle[:, :2]) ** 2, -1)   # (F,) hip over the ankle

        def height(knee):
            d = distance_for_line_angle(u1, u2, knee)
            return feet[f].ankle[:, 2] - o[:, 2] + np.sqrt(np.maximum(d ** 2 - horiz2, 1e-6))
        holds = feet[f].contact | (np.nan_to_num(feet[f].swing_u, nan=0.0) > LATE_SWING)
        # in pre-swing the trailing knee bends on into toe-off (it never re-extends)
        pre = np.nan_to_num(preswing_share(plan, f), nan=0.0)
        k_min = MIN_KNEE_STANCE + (np.deg2rad(cfg.knee_preswing_deg) - MIN_KNEE_STANCE) * smoothstep(pre)
        reach = np.minimum(reach, np.where(holds, height(k_min), np.inf))
        w = leading_share(plan, f)
        lead = feet[f].contact & np.isfinite(w) & (w <= MIDSTANCE)
        profile = np.minimum(profile, np.where(lead, height(stance_knee_profile(cfg, np.nan_to_num(w))), np.inf))
    z = np.minimum(np.minimum(profile, reach), pelvis.z_nom)
    smooth = np.minimum(gaussian_filter1d(z, 1.5, mode="nearest"), pelvis.z_nom)
    return pelvis_below(smooth, reach, width=3, sigma=1.5)         # the reach clip without a kink


def preswing_heel_rise(sk: Skeleton, plan: WalkPlan, pelvis: PelvisPath, t: np.ndarray,
                       feet: tuple[FootMotion, FootMotion]) -> tuple[FootMotion, FootMotion]:
    """Stage 4b: the heel rises with the knee, so that the trailing knee flexes on from heel
    off into toe-off and never re-extends.

    Over the toe rocker of each stance the foot's pitch about its toe pivot (which stays
    on the floor) is chosen so that the knee of the pelvis at ``t (F, 3)`` follows the
    planned roll's knee angle down to its minimum, then rises smoothly (smoothstep) from
    there to its angle at toe-off, never above the most the leg can still bend later in
    the rocker (the hip moves away from the toes; the foot pitches at most
    ``PRESWING_EXTRA`` beyond the planned roll).  The planned roll alone would straighten
    the knee again as the pelvis rises out of double support.  The pelvis height followed
    is smoothed over ``PRESWING_HIP_SMOOTH`` frames.  The pitch change ``dp`` at toe-off
    goes on at its rate for ~``PRESWING_RATE_FRAMES`` frames and dies out over the first
    ``PRESWING_CARRY`` of the swing (the foot turning about the same point).
    """
    out = []
    pitches = np.linspace(0.0, PRESWING_PITCH_MAX, PRESWING_GRID)                 # (G,) foot pitch candidates
    q = sk.toe                                                                   # (3,) toe pivot, foot frame
    Rq = rot_y(pitches)                                                          # (G, 3, 3)
    ts = t.copy()
    ts[:, 2] = gaussian_filter1d(t[:, 2], PRESWING_HIP_SMOOTH, mode="nearest")   # (F, 3) without the pelvis's kinks
    for f, fm in enumerate(feet):
        u1, u2 = sk.rest[KNEES[f]] - sk.rest[HIPS[f]], sk.rest[ANKLES[f]] - sk.rest[KNEES[f]]
        p_now = np.arctan2(-fm.foot_R[:, 2, 0], fm.foot_R[:, 2, 2])              # (F,) planned foot pitch
        roll = fm.contact & (p_now > 1e-3)                                       # (F,) toe-rocker frames
        idx = np.flatnonzero(roll)
        if not len(idx):
            out.append(fm)
            continue
        hip = ts[idx] + np.einsum("sij,j->si", pelvis.R[idx], sk.rest[HIPS[f]])  # (S, 3)
        k_now = knee_angle_for_distance(u1, u2, np.linalg.norm(hip - fm.ankle[idx], axis=-1))   # (S,)
        pivot = fm.ankle[idx] + np.einsum("sij,j->si", fm.foot_R[idx], q)         # (S, 3) world toe pivot
        Rz = fm.foot_R[idx] @ rot_y(-p_now[idx])                                 # (S, 3, 3) yaw only
        cand = pivot[:, None] - np.einsum("sij,gjk,k->sgi", Rz, Rq, q)            # (S, G, 3) ankles
        # the hip-ankle distance falls with the pitch until the ankle points at the hip
        dist = np.linalg.norm(hip[:, None] - cand, axis=-1)                      # (S, G)
        dist = np.where(pitches[None] <= p_now[idx, None] + PRESWING_EXTRA, dist, np.inf)   # at most this much steeper
        dist = np.minimum.accumulate(dist, axis=1)
        k_reach = knee_angle_for_distance(u1, u2, dist[:, -1])                   # (S,) most the knee can bend
        seg = np.cumsum(np.concatenate([[True], np.diff(idx) > 1])) * 10.0   # (S,) rad offset per rocker
        k_min = np.minimum.accumulate(k_now - seg) + seg                         # (S,) running min since heel off
        last_of = np.concatenate([np.flatnonzero(np.diff(seg)), [len(seg) - 1]])  # last frame of each rocker
        after = k_min <= k_min[last_of][np.cumsum(np.concatenate([[0], np.diff(seg) > 0]))] + 1e-9   # past its min
        k_run = np.maximum.accumulate(np.where(after, k_now, -1.0) + seg) - seg  # running max since then
        k_late = np.minimum.accumulate((k_reach + seg)[::-1])[::-1] - seg        # least reach from here to toe-off
        k_want = np.where(after, np.minimum(k_run, k_late), k_now)               # (S,) non-decreasing past the min
        bounds = np.concatenate([[0], last_of + 1])
        for a, b in zip(bounds[:-1], bounds[1:]):                                # each rocker (a step):
            m = a + int(np.argmax(after[a:b]))                                   # its knee minimum
            if b - m >= 2:                                                       # a smooth rise to the knee at toe-off
                r = smoothstep(np.arange(b - m) / (b - m - 1.0))
                k_want[m:b] = np.minimum(k_now[m] + (k_late[b - 1] - k_now[m]) * r, k_late[m:b])
        d_want = distance_for_knee_angle(u1, u2, k_want)                         # (S,)
        close = dist <= d_want[:, None] + 1e-9                                   # (S, G)
        S = np.arange(len(idx))
        j = np.clip(np.argmax(close, axis=1), 1, PRESWING_GRID - 1)               # first pitch close enough
        d0, d1 = dist[S, j - 1], dist[S, j]
        w = np.clip((d0 - d_want) / np.maximum(d0 - d1, 1e-9), 0.0, 1.0)
        p_new = np.where(close[:, 0], pitches[0], pitches[j - 1] + w * (pitches[j] - pitches[j - 1]))
        dp = np.zeros(len(t))
        dp[idx] = p_new - p_now[idx]
        # carry the toe-off value into the swing, dying out
        sw = fm.swing_k >= 0
        last = roll & ~np.concatenate([roll[1:], [False]])                       # (F,) last rocker frames
        since = np.maximum.accumulate(np.where(last, np.arange(len(t)), -1))     # (F,) the last of them so far
        L = np.maximum(since, 1)
        v_L = np.where(since >= 1, dp[L] - dp[L - 1], 0.0)                       # (F,) rad/frame at toe-off
        n_L = np.arange(len(t)) - L                                              # (F,) frames since
        carried = np.where(since >= 0, dp[L] + v_L * PRESWING_RATE_FRAMES * (1.0 - np.exp(-n_L / PRESWING_RATE_FRAMES)),
                           0.0) * (1.0 - smoothstep(np.nan_to_num(fm.swing_u, nan=1.0) / PRESWING_CARRY))
        dp = np.where(sw, carried, dp)
        dp = np.where(roll, dp, gaussian_filter1d(dp, 1.0, mode="nearest") * sw)   # (F,) smoothed in the swing
        dp = np.maximum(dp, -np.where(roll, p_now, np.inf))                      # the heel stays above the floor
        R_dp = rot_y(dp)                                                         # (F, 3, 3)
        ankle = fm.ankle + np.einsum("tij,tj->ti", fm.foot_R, q[None] - np.einsum("tij,j->ti", R_dp, q))
        out.append(FootMotion(ankle, fm.foot_R @ R_dp, fm.toe - np.where(fm.contact | sw, dp, 0.0),
                              fm.swing_u, fm.swing_k, fm.contact))
    return out[0], out[1]


def swing_ankles(sk: Skeleton, cfg: MotionConfig, plan: WalkPlan, pelvis: PelvisPath, t: np.ndarray,
                 feet: tuple[FootMotion, FootMotion], floor_fn=None, style: GaitStyle | None = None) -> np.ndarray:
    """Stage 5: (F, 2, 3) ankles with the swinging feet lifted.

    The swing knee follows a flexion curve from its toe-off angle up to
    ``knee_swing_peak_deg`` (at ``swing_peak_at`` of the swing) and down to
    its heel-strike angle; the ankle is raised to where the leg of the pelvis
    at ``t (F, 3)`` puts it, then further where the heel, toe, toe tip or
    points just ahead of / behind the foot would come closer than
    ``foot_clearance`` to the floor (``floor_fn``, else the path's height).
    ``style``: the walker's left/right knee-peak difference.
    """
    ankle = np.stack([feet[0].ankle, feet[1].ankle], axis=1)   # (F, 2, 3)
    asym = 0.0 if style is None else style.knee_peak_asymmetry_deg
    up = cfg.swing_peak_at
    for f in (0, 1):
        k_pk = np.deg2rad(cfg.knee_swing_peak_deg + SIDE[f] * asym)
        su, sid = feet[f].swing_u, feet[f].swing_k
        sw = sid >= 0
        if not sw.any():
            continue
        u1 = sk.rest[KNEES[f]] - sk.rest[HIPS[f]]
        u2 = sk.rest[ANKLES[f]] - sk.rest[KNEES[f]]
        hip = t[sw] + np.einsum("tij,j->ti", pelvis.R[sw], sk.rest[HIPS[f]])     # (S, 3)
        a = ankle[sw, f]                                                          # (S, 3)
        horiz2 = np.sum((hip[:, :2] - a[:, :2]) ** 2, -1)
        k_base = knee_angle_for_distance(u1, u2, np.linalg.norm(hip - a, axis=-1))
        ids = sid[sw]
        first = np.concatenate([[True], ids[1:] != ids[:-1]])
        last = np.concatenate([ids[1:] != ids[:-1], [True]])
        k0 = np.repeat(k_base[first], np.diff(np.concatenate([np.flatnonzero(first), [len(ids)]])))
        k1 = np.repeat(k_base[last], np.diff(np.concatenate([np.flatnonzero(first), [len(ids)]])))
        u = su[sw]
        k_want = np.where(u < up, k0 + (k_pk - k0) * smoothstep(u / up),
                          k_pk + (k1 - k_pk) * smoothstep((u - up) / (KNEE_EXTENDED_AT - up)))
        k_want = np.maximum(k_want, k_base)
        d_want = distance_for_knee_angle(u1, u2, k_want)
        ok = d_want ** 2 > horiz2 + 1e-4
        z_want = hip[:, 2] - np.sqrt(np.where(ok, d_want ** 2 - horiz2, 1.0))
        a[:, 2] = np.where(ok, np.maximum(z_want, a[:, 2]), a[:, 2])
        # clearance of heel, toe, toe tip and points just ahead of / behind the foot
        # (a kerb's face must be cleared before the toes are over it)
        pts = np.stack([sk.heel, sk.toe, sk.toe_tip, sk.toe_tip + np.array([LOOK_AHEAD, 0.0, 0.0]),
                        sk.heel - np.array([0.5 * LOOK_AHEAD, 0.0, 0.0])])  # (5, 3) foot frame
        wpts = a[:, None] + np.einsum("tij,kj->tki", feet[f].foot_R[sw], pts)  # (S, 5, 3)
        floor = np.broadcast_to(plan.curve.floor(pelvis.s[sw])[:, None], wpts.shape[:2])  # (S, 5)
        if floor_fn is not None:
            under = np.asarray(floor_fn(wpts[..., :2].reshape(-1, 2)), dtype=np.float64).reshape(wpts.shape[:2])
            floor = np.where(np.isfinite(under), np.maximum(under, floor), floor)
        gap = (wpts[..., 2] - floor).min(1)                                      # (S,)
        win = smoothstep(u / 0.15) * smoothstep((1.0 - u) / 0.15)
        fade = smoothstep((1.0 - u) / CLEARANCE_FADE) ** 2      # (S,) a near-straight leg: 7 mm = 15 deg of knee
        a[:, 2] += gaussian_filter1d(np.maximum(cfg.foot_clearance - gap, 0.0) * win, 1.0) * fade
        ankle[sw, f] = a
    return ankle


def walk_labels(plan: WalkPlan, feet: tuple[FootMotion, FootMotion]) -> WalkLabels:
    """Stage 6: anchor states, locomotion phase and planned foot contacts.

    Locomotion lasts from the first heel rise (toe rocker before the first
    lift) to the end of the last heel rocker.  The phase is 0 at each left
    heel strike and 0.5 at each right one, linear in between, and runs on
    (at the first / last step's rate) before the first and after the last
    heel strike.
    """
    fs, ds, n, times = plan.steps, plan.ds, plan.n, plan.times
    t_lo = max(0.0, fs.T[0] + ds[1] - 0.45 * fs.tau[1])
    t_hi = fs.T[n] + 0.12 * fs.tau[n]
    loco = (times >= t_lo) & (times < t_hi)
    states = np.where(loco, AnchorState.LOCOMOTION, AnchorState.IDLE).astype(np.int8)
    u_keys = np.concatenate([[0.0], np.cumsum(np.full(n, 0.5))])  # (n+1,) unwrapped phase at T[0..n]
    u_keys += (0.0 if fs.foot[1] == 0 else 0.5) - 0.5
    u = np.interp(times, fs.T, u_keys)
    u = u + np.minimum(times - fs.T[0], 0.0) * 0.5 / fs.tau[1] + np.maximum(times - fs.T[n], 0.0) * 0.5 / fs.tau[n]
    phase = np.where(loco, np.mod(u, 1.0), 0.0).astype(np.float32)
    phase[phase >= 1.0] = 0.0
    contact = np.zeros((len(times), 4), bool)
    contact[:, 0], contact[:, 1] = feet[0].contact, feet[1].contact
    return WalkLabels(states, phase, u, contact)


def arm_swing(cfg: MotionConfig, pelvis: PelvisPath, cycles: np.ndarray, t: np.ndarray,
              clearance_fn=None, arm_swing_scale: float = 1.0) -> np.ndarray:
    """Stage 7: (F, 22, 3, 3) upper-body local rotations; the arms swing against the legs.

    Each arm swings (shoulder ``arm_swing_deg``, elbow ``elbow_swing_deg``:
    flexed as it swings forward, extended behind) in phase with the opposite
    leg; the amplitude grows from ``arm_swing_floor`` of it at a standstill to
    all of it at 1.3 m/s (gait intensity ``pelvis.amp``), is scaled by
    ``arm_swing_scale`` (a per-motion style) and, with ``clearance_fn``, damped
    where the free space around the pelvis at ``t (F, 3)`` is below
    ``ARM_CLEAR_MIN + ARM_CLEAR_RANGE``.  The shoulder line counter-rotates
    against the pelvis (``thorax_rotation_deg``, in phase with the arms: the
    shoulder of the forward arm leads) and the neck undoes that rotation, so
    the head faces the heading.
    """
    F = len(t)
    a1 = np.minimum(pelvis.amp, 1.0)                          # (F,) gait intensity, at most 1.3 m/s's
    g = cfg.arm_swing_floor + (1.0 - cfg.arm_swing_floor) * pelvis.amp   # (F,) swing growth with speed
    g = g * smoothstep(pelvis.amp / 0.15)                     # (F,) ... and none standing still
    damp = np.ones(F)
    if clearance_fn is not None:
        clear = np.asarray(clearance_fn(t[:, :2]), dtype=np.float64)
        clear = np.where(np.isfinite(clear), clear, 1.0)
        damp = gaussian_filter1d(smoothstep((clear - ARM_CLEAR_MIN) / ARM_CLEAR_RANGE), 3.0)
    w = np.cos(2 * np.pi * cycles)                            # (F,) +1 at each heel strike
    arm = float(arm_swing_scale) * g * damp                   # (F,) share of the full swing
    sh_l = -np.deg2rad(cfg.arm_swing_deg) * arm * w           # left arm back at a left heel strike
    sh_r = -sh_l
    e_mean = ELBOW_REST + (np.deg2rad(cfg.elbow_flexion_deg) - ELBOW_REST) * a1
    e_sw = np.deg2rad(cfg.elbow_swing_deg) * arm * w
    el_l = np.maximum(e_mean - e_sw, ELBOW_REST * 0.5)        # flexed forward, extended back
    el_r = np.maximum(e_mean + e_sw, ELBOW_REST * 0.5)
    thorax = np.deg2rad(cfg.thorax_rotation_deg) * np.minimum(pelvis.amp, 1.25) * w   # (F,) shoulder line, left +
    return upper_body(F, sh_l, sh_r, el_l, el_r, trunk_pitch=np.deg2rad(2.0) * a1,
                      trunk_yaw=thorax - pelvis.rot, head_yaw=-thorax)


def end_stand(plan: WalkPlan) -> Stand:
    """The standing state after the closing step: the last two footprints, facing the end heading."""
    fs, n, L = plan.steps, plan.n, plan.curve.length
    left_last = fs.foot[n - 1] == 0                           # step n-1 is the left foot's
    return Stand(np.stack([fs.pos[n - 1] if left_last else fs.pos[n],
                           fs.pos[n] if fs.foot[n] == 1 else fs.pos[n - 1]]),
                 np.array([fs.yaw[n - 1], fs.yaw[n]])[[0, 1] if left_last else [1, 0]],
                 float(plan.heading(np.array([L]))[0]), float(plan.curve.floor(np.array([L]))[0]))


def walk_track(sk: Skeleton, cfg: MotionConfig, start: Stand, path_xy: np.ndarray,
               path_z: np.ndarray, speed: float, end_yaw: float | None = None,
               first_foot: int = 0, floor_fn=None, clearance_fn=None,
               style: GaitStyle | None = None) -> tuple[Track, Stand]:
    """Walk from ``start`` along ``path_xy (P, 2)`` (floor heights ``path_z (P,)``).

    The path should start at the pelvis of ``start``.  Returns the track
    (frames at ``(k + 1) / fps``) and the standing state at its end, facing
    ``end_yaw`` (default: the path's end tangent).  ``floor_fn`` maps xy
    points (N, 2) to the floor height under them (NaN where unknown; default:
    the path's height), used for the footprints and the swing-foot clearance
    over steps.  ``clearance_fn`` maps xy points (N, 2) to the free distance
    around them (m); in passages narrower than a swinging arm the arm swing
    is damped.  ``style``: the walker's :class:`~demos_ros.core.procedural.style.GaitStyle`
    (default: the neutral walker).  The stages: :func:`plan_walk`, :func:`foot_stances` and
    :func:`foot_trajectory`, :func:`pelvis_path`, :func:`pelvis_height`,
    :func:`preswing_heel_rise`, :func:`swing_ankles`, :func:`walk_labels`, :func:`arm_swing`; before and
    after them the turns on the spot where the start yaw or ``end_yaw`` is
    more than ``cfg.turn_on_spot_deg`` off the path's tangent (the track
    holds them too).
    """
    curve = PathCurve(path_xy, path_z, cfg.path_smoothing)
    if curve.length < 0.05:
        raise WalkError(f"walk: the path is only {curve.length:.3f} m long; stand or turn instead")
    on_spot = np.deg2rad(cfg.turn_on_spot_deg)
    ends = curve.tangent_yaw(np.array([0.0, curve.length]))            # (2,) path tangent at both ends
    before = None
    if abs(wrap(start.yaw - ends[0])) > on_spot:                       # turn first, then walk forwards
        before, start = turn_on_spot(sk, cfg, start, float(ends[0]))
    turn_end = end_yaw is not None and abs(wrap(end_yaw - ends[1])) > on_spot
    end_xy = curve.at(np.array([curve.length]))[0]
    if turn_end and curve.length > cfg.turn_end_back + 0.3:            # stop short, step back while turning
        s_cut = np.linspace(0.0, curve.length - cfg.turn_end_back, max(2, int(curve.length / DENSE)))
        curve = PathCurve(curve.at(s_cut), curve.floor(s_cut), 0.0)
    plan = plan_walk(sk, cfg, start, curve, speed, None if turn_end else end_yaw, first_foot, floor_fn,
                     style)
    feet = tuple(foot_trajectory(sk, cfg, foot_stances(plan, start, f), plan.times, f,
                                 FootJointPath(sk, curve, plan.heading, f)) for f in (0, 1))
    pelvis = pelvis_path(sk, cfg, plan, style)
    t = np.concatenate([pelvis.xy, pelvis_height(sk, cfg, plan, pelvis, feet)[:, None]], axis=1)   # (F, 3)
    feet = preswing_heel_rise(sk, plan, pelvis, t, feet)
    ankle = swing_ankles(sk, cfg, plan, pelvis, t, feet, floor_fn, style)               # (F, 2, 3)
    labels = walk_labels(plan, feet)
    local = arm_swing(cfg, pelvis, labels.cycles, t, clearance_fn,
                      arm_swing_scale=1.0 if style is None else style.arm_swing_scale)
    foot_R = np.stack([feet[0].foot_R, feet[1].foot_R], axis=1)                         # (F, 2, 3, 3)
    F = len(t)
    pole = np.stack([np.stack([np.cos(y), np.sin(y), np.zeros(F)], -1)
                     for y in (yaw_of_matrix(foot_R[:, 0]), yaw_of_matrix(foot_R[:, 1]))], axis=1)  # (F, 2, 3)
    track = Track(t=t, R=pelvis.R, ankle=ankle, foot_R=foot_R,
                  toe=np.stack([feet[0].toe, feet[1].toe], axis=1), pole=pole, local=local,
                  ik_weight=np.ones(F), states=labels.states, phase=labels.phase, contact=labels.contact)
    stand = end_stand(plan)
    tracks = [track] if before is None else [before, track]
    if turn_end:                                                        # walk forwards, then turn
        after, stand = turn_on_spot(sk, cfg, stand, float(end_yaw), end_xy)
        tracks.append(after)
    return Track.concat(tracks), stand
