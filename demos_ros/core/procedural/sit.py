"""Sitting down on a seat (chair, sofa, bench or a bed edge), sitting still, standing up.

The seated pose is fitted to the seat once (:func:`fit_seated`): the body
faces the seat's yaw, its feet stand on the floor in front of the seat, the
legs are solved by IK, and the pelvis is placed along the seat's forward
axis as far back as the furniture allows (no vertex inside it, the back
more than ``back_clearance`` from a backrest so the back is not an anchor,
the gluteus over the seat) and at the height where the lowest gluteus or
thigh vertex over the seat rests on its top.  These measurements use one
body-model pass and the scene's exact primitive distances.

The stand-to-sit transition keeps the feet planted on the same footprints
the walk ended on: the trunk flexes forward (peak ``trunk_flexion_deg``),
the pelvis travels back first and then down, reaching the seat at the end;
the arms move from hanging to resting on the thighs.  Sit-to-stand is its
own motion (:mod:`demos_ros.core.procedural.stand_up`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core.body.model import BodyModel, BodyParams
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.skeleton import L_ANKLE, Skeleton, rot_y, rot_z
from demos_ros.core.procedural.stand import ELBOW_REST, Stand, breathing, minjerk, standing_height, standing_track
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig
from demos_ros.core.world.geometry import footprint_sdf, primitive_sdf

log = logging.getLogger(__name__)

#: m, the back must stay this far from a backrest (the annotator's contact threshold is 5 cm)
BACK_CLEARANCE = 0.07
#: m, gluteus/thigh resting depth into the seat top (soft contact)
SEAT_SINK = 0.008
#: m, only vertices less than this in front of the pelvis carry the body (gluteus, upper thighs)
PROXIMAL = 0.12
#: m, deepest vertex accepted in a fitted seated pose (thighs pressing into a soft seat edge;
#: under the 2 cm bound)
PEN_OK = 0.017
#: m, how deep the gluteus and upper thighs may rest in the seat
REST_SINK = 0.012
#: m, largest gluteus gap over the seat of a candidate seated pose (legs too short to reach the
#: floor from deep on a high seat lift the body off it: such a body sits nearer the front edge)
SEATED_GAP_OK = 0.025
#: share of the gluteus vertices that must be over the seat (2 cm inside its edge); a body
#: perched on the front edge of a high bed has ~0.45 of them there
GLUTEUS_OVER = 0.4
KNEE_BEYOND_EDGE = 0.07            # m, knee joint in front of the seat's front edge
SEATED_LEAN = np.deg2rad(6.0)        # forward trunk lean while seated
SEATED_TILT = np.deg2rad(15.0)       # posterior pelvic tilt while seated (the spine keeps the trunk upright)
SEATED_SHOULDER = np.deg2rad(15.0)   # hands resting over the thighs
SEATED_ELBOW = np.deg2rad(50.0)


@dataclass(frozen=True)
class SeatedPose:
    """A fitted seated pose: pelvis ``t (3,)`` / yaw, feet as a :class:`Stand`."""

    t: np.ndarray
    yaw: float
    stand: Stand          # the footprints (also where the body stands before sitting)
    height: float         # seat top height
    gluteus_gap: float    # lowest gluteus vertex above the seat top in the fitted pose (m)
    clear: bool = True    # no vertex deeper than PEN_OK in the furniture, back clear of a backrest
    edge: float = 0.3     # m, from the pelvis forward (along yaw) to the seat's front edge

    def usable(self, contact_distance: float) -> bool:
        """The gluteus rests on the seat (well within the contact distance) and nothing sinks in."""
        return self.clear and self.gluteus_gap < 0.6 * contact_distance


def _seated_track(sk: Skeleton, t: np.ndarray, yaw: float, stand: Stand, T: int = 1,
                  breath=0.0) -> Track:
    R = np.broadcast_to(rot_z(yaw) @ rot_y(-SEATED_TILT), (T, 3, 3)).copy()
    local = upper_body(T, SEATED_SHOULDER, SEATED_SHOULDER, SEATED_ELBOW, SEATED_ELBOW,
                       trunk_pitch=SEATED_LEAN + SEATED_TILT + breath, arm_abduction=np.deg2rad(8.0))
    contact = np.ones((T, 4), bool)
    contact[:, 3] = False
    return standing_track(np.broadcast_to(t, (T, 3)).copy(), R, stand, local,
                          states=np.full(T, AnchorState.SITTING), contact=contact)


def _vertices(model: BodyModel, sk: Skeleton, track: Track) -> np.ndarray:
    local, _ = solve_track(track, sk)
    T = len(track)
    out = model.forward(BodyParams(t=track.t, r=track.R, betas=np.broadcast_to(sk.betas, (T, len(sk.betas))),
                                   body_pose=to_smplx_body_pose(local)))
    return out.vertices.numpy().astype(np.float64)


def fit_seated(model: BodyModel, sk: Skeleton, parts: dict, seat_xy, seat_height: float, yaw: float,
               floor: float, primitives: list, support=None) -> SeatedPose:
    """Fit the seated pose on a seat (see the module docstring).

    ``seat_xy`` a point on the seat top, ``yaw`` the direction the seated
    body faces, ``primitives`` the scene primitives near the seat (exact
    distances), ``support`` the primitive whose top is the seat (default:
    the one whose top is closest to ``seat_height`` under ``seat_xy``).
    """
    fwd = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-fwd[1], fwd[0]])
    seat_xy = np.asarray(seat_xy, dtype=np.float64)
    if support is None:
        under = [p for p in primitives if footprint_sdf(seat_xy[None], p)[0] <= 0.0]
        support = min(under or primitives, key=lambda p: abs(p.z_range[1] - seat_height))
    thigh = float(sk.thigh.mean())
    lat = abs(sk.rest[L_ANKLE, 1]) * 0.95
    z0 = seat_height + sk.gluteus_drop
    offsets = np.arange(-0.30, 0.36, 0.03)                   # pelvis positions along fwd
    C = len(offsets)
    # one batched pass: every candidate offset, feet in front of the knees
    ts = np.stack([np.r_[seat_xy + o * fwd, z0] for o in offsets])                 # (C, 3)
    stands = []
    tracks = []
    # feet where the shin leaves the thighs level (knee at hip height) or slightly rising
    shin = float(sk.shin.mean())
    dz = z0 + sk.rest[1, 2] - (floor + sk.ankle_height)
    foot_fwd = thigh + 0.6 * np.sqrt(max(shin ** 2 - dz ** 2, 0.0))
    for c in range(C):
        foot_xy = ts[c, :2] + foot_fwd * fwd
        feet = np.stack([np.r_[foot_xy + s * lat * left, floor + sk.ankle_height] for s in (1.0, -1.0)])
        st = Stand(feet, np.array([yaw, yaw]), float(yaw), float(floor))
        stands.append(st)
        tracks.append(_seated_track(sk, ts[c], yaw, st))
    V = _vertices(model, sk, Track.concat(tracks))                                 # (C, V, 3)
    # lift: the lowest gluteus or thigh vertex over the seat rests on its top (vertices
    # well below the top are the hanging shins and feet)
    g_ids = np.asarray(parts["gluteus"])
    hands = np.union1d(parts["left_hand"], parts["right_hand"])
    body_ids = np.setdiff1d(np.arange(V.shape[1]), hands)[::3]                      # resting vertices
    sub = V[:, body_ids]                                                            # (C, N, 3)
    over = footprint_sdf(sub.reshape(-1, 3)[:, :2], support).reshape(C, -1) < -0.01
    over &= sub[..., 2] > seat_height - 0.12
    over &= np.einsum("cnk,k->cn", sub[..., :2] - ts[:, None, :2], fwd) < PROXIMAL   # gluteus, upper thighs
    lift = _seat_lift(V[:, g_ids, 2].min(1), np.where(over, sub[..., 2], np.inf).min(1), seat_height)
    sub = sub + np.stack([np.zeros(C), np.zeros(C), lift], -1)[:, None]
    flat = sub.reshape(-1, 3)
    d = np.full(len(flat), np.inf)
    for p in primitives:
        np.minimum(d, primitive_sdf(flat, p), out=d)
    d = d.reshape(C, -1)
    pen = d.min(1)                                                                  # (C,)
    back_ids = np.asarray(parts["back"])[::2]
    Vb = V[:, back_ids] + np.stack([np.zeros(C), np.zeros(C), lift], -1)[:, None]
    db = np.full(Vb.shape[0] * Vb.shape[1], np.inf)
    for p in primitives:
        np.minimum(db, primitive_sdf(Vb.reshape(-1, 3), p), out=db)
    back_gap = db.reshape(C, -1).min(1)
    Vg = V[:, g_ids]
    g_over = (footprint_sdf(Vg.reshape(-1, 3)[:, :2], support).reshape(C, -1) < -0.02).mean(1)
    g_gap = V[:, g_ids, 2].min(1) + lift - seat_height                           # (C,)
    ok = (pen > -PEN_OK) & (back_gap > BACK_CLEARANCE) & (g_over > GLUTEUS_OVER) & (g_gap < SEATED_GAP_OK)
    log.debug("fit_seated offsets %s pen %s back %s glute %s gap %s", offsets.round(2), pen.round(3),
              back_gap.round(3), g_over.round(2), g_gap.round(3))
    # preferred: the knees just beyond the front edge of the seat
    march = seat_xy[None] + np.arange(0.0, 1.5, 0.01)[:, None] * fwd[None]
    outside = np.flatnonzero(footprint_sdf(march, support) > 0.0)
    e0 = 0.01 * outside[0] if len(outside) else 0.0
    pref = e0 - thigh - KNEE_BEYOND_EDGE
    order = np.argsort(np.abs(offsets - pref), kind="stable")
    good = [int(i) for i in order if ok[i]]
    if not good:
        good = [int(np.argmax(pen + np.minimum(back_gap - BACK_CLEARANCE, 0.0)))]
        log.info("fit_seated: no clear seated pose on the seat at %s; using the least penetrating one "
                 "(depth %.3f m)", np.round(seat_xy, 2), -pen[good[0]])
    best = None
    for c in good[:12]:
        t, v = _refine_height(model, sk, ts[c] + np.array([0.0, 0.0, lift[c]]), yaw, stands[c],
                              g_ids, body_ids, support, seat_height)
        dmin = _min_distance(v, primitives)
        dback = _min_distance(v[np.asarray(parts["back"])], primitives)
        gap = float(v[g_ids, 2].min() - seat_height)
        score = min(dmin + PEN_OK, 0.0) + min(dback - BACK_CLEARANCE, 0.0) + min(SEATED_GAP_OK - gap, 0.0)
        log.debug("fit_seated candidate %.2f: deepest %.3f m, back gap %.3f m, gluteus gap %.3f m", offsets[c],
                  dmin, dback, gap)
        if best is None or score > best[0]:
            best = (score, c, t, v)
        if score >= 0.0:
            break
    score, c, t, v = best
    g_gap = float(v[g_ids, 2].min() - seat_height)
    clear = bool(score >= 0.0)
    return SeatedPose(t=t, yaw=float(yaw), stand=stands[c], height=float(seat_height), gluteus_gap=g_gap,
                      clear=clear, edge=float(e0 - offsets[c]) if len(outside) else 0.3)


def _distances(v: np.ndarray, primitives: list) -> np.ndarray:
    d = np.full(len(v), np.inf)
    for p in primitives:
        np.minimum(d, primitive_sdf(v, p), out=d)
    return d


def _min_distance(v: np.ndarray, primitives: list) -> float:
    return float(_distances(v, primitives).min())


def _seat_lift(glute_min, rest_min, seat_height):
    """Height change that seats the gluteus ``SEAT_SINK`` into the seat, unless another
    resting vertex (a thigh) would then sink deeper than ``PEN_OK``: it stops there."""
    by_glute = seat_height - SEAT_SINK - glute_min
    by_rest = seat_height - REST_SINK - rest_min
    return np.maximum(by_glute, by_rest)


def _refine_height(model, sk, t, yaw, stand, g_ids, body_ids, support, seat_height):
    """Re-solve the legs for the pelvis at ``t`` and set its height so the lowest
    gluteus or thigh vertex over ``support`` rests on the seat top; (t, vertices)."""
    for _ in range(3):
        v = _vertices(model, sk, _seated_track(sk, t, yaw, stand))[0]
        vb = v[body_ids]
        fwd = np.array([np.cos(yaw), np.sin(yaw)])
        sel = (footprint_sdf(vb[:, :2], support) < -0.01) & (vb[:, 2] > seat_height - 0.12)
        sel &= (vb[:, :2] - t[:2]) @ fwd < PROXIMAL
        dz = float(_seat_lift(v[g_ids, 2].min(), vb[sel, 2].min() if sel.any() else np.inf, seat_height))
        t = t + np.array([0.0, 0.0, dz])
        if abs(dz) < 5e-4:
            break
    v = _vertices(model, sk, _seated_track(sk, t, yaw, stand))[0]
    return t, v


def sit_down_track(sk: Skeleton, cfg: MotionConfig, seated: SeatedPose, duration: float,
                   contact: AnnotationConfig) -> Track:
    """Stand-to-sit over ``duration`` s from standing on ``seated.stand`` (F frames);
    sitting from the frame the gluteus is within ``contact``'s distance and speed."""
    fps = FPS
    F = max(2, int(round(duration * fps)))
    u = np.arange(F + 1) / F                                   # includes the standing start
    st = seated.stand
    p0 = np.r_[st.pelvis_xy(sk), st.floor + standing_height(sk, cfg)]
    p1 = seated.t
    h = minjerk(u / 0.8)                                       # pelvis goes back first ...
    v = minjerk((u - 0.15) / 0.85)                             # ... and down, reaching the seat at the end
    t = np.empty((F + 1, 3))
    t[:, :2] = p0[:2] + (p1[:2] - p0[:2]) * h[:, None]
    t[:, 2] = p0[2] + (p1[2] - p0[2]) * v
    bump = np.sin(np.pi * np.clip(u / 0.95, 0.0, 1.0)) ** 2
    trunk = np.deg2rad(cfg.trunk_flexion_deg) * bump + SEATED_LEAN * minjerk(u)
    pelvis_tilt = 0.35 * np.deg2rad(cfg.trunk_flexion_deg) * bump
    R = rot_z(np.full(F + 1, seated.yaw)) @ rot_y(pelvis_tilt - SEATED_TILT * minjerk(u))
    a = minjerk(u)
    local = upper_body(F + 1, SEATED_SHOULDER * a, SEATED_SHOULDER * a,
                       ELBOW_REST + (SEATED_ELBOW - ELBOW_REST) * a, ELBOW_REST + (SEATED_ELBOW - ELBOW_REST) * a,
                       trunk_pitch=trunk - 0.35 * np.deg2rad(cfg.trunk_flexion_deg) * bump + SEATED_TILT * minjerk(u),
                       arm_abduction=np.deg2rad(8.0) * a)
    # ground truth: sitting once the gluteus is within contact distance of the seat and slow
    gap = seated.gluteus_gap + (t[:, 2] - p1[2])
    speed = np.abs(np.gradient(t[:, 2])) * fps
    sitting = (gap < contact.contact_distance) & (speed < contact.contact_speed)
    sitting = np.maximum.accumulate(sitting)
    states = np.where(sitting, AnchorState.SITTING, AnchorState.IDLE)
    contact = np.ones((F + 1, 4), bool)
    contact[:, 2] = sitting
    contact[:, 3] = False
    tr = standing_track(t, R, st, local, states=states, contact=contact)
    return Track(**{k: v[1:] for k, v in tr.__dict__.items()})


def seated_frame(sk: Skeleton, seated: SeatedPose) -> Track:
    """One frame of the fitted seated pose, without breathing (what sitting tracks start and end with)."""
    return _seated_track(sk, seated.t, seated.yaw, seated.stand)


def reverse(track: Track, last) -> Track:
    """``track`` played backwards, starting after its last frame and ending on ``last`` (a 1-frame track)."""
    rev = Track(**{k: v[::-1][1:] for k, v in track.__dict__.items()})
    return Track.concat([rev, last])


def sit_idle_track(sk: Skeleton, cfg: MotionConfig, seated: SeatedPose, duration: float,
                   rng: np.random.Generator) -> Track:
    """Sitting still (breathing) for ``duration`` s."""
    T = max(1, int(round(duration * FPS)))
    breath = breathing(T, duration, FPS, 1.2, rng)
    return _seated_track(sk, seated.t, seated.yaw, seated.stand, T, breath)
