"""Lying down on a bed from sitting on its edge, lying still, getting up (reverse).

Three key poses, slerped joint by joint (root included):

* **K0 seated** on the bed edge facing out (legs from IK, feet on the floor);
* **K1 long-sitting**: knees extended first (legs lifted to the mattress
  height), then the body turns by ~90 deg to face the foot end of the bed;
* **K2 supine**: the trunk lowers onto the mattress while the hips extend,
  the back resting on the mattress (root placed from one body-model pass so
  that the lowest vertex lies on the mattress top), head clear of the
  headboard.

Ground truth: SITTING while the gluteus carries the body, LYING from the
frame at which at least a tenth of the back vertices come within
``contact_distance`` of the bed (exact primitive distances on the
generator's own poses).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core.body.model import BodyModel, BodyParams
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pose import LEG_JOINTS, slerp, solve_track, to_smplx_body_pose
from demos_ros.core.procedural.sit import SeatedPose, _seated_track
from demos_ros.core.procedural.skeleton import ANKLES, HIPS, KNEES, SPINE2, SPINE3, Skeleton, rot_y, rot_z
from demos_ros.core.procedural.stand import breathing, minjerk, smoothstep, wrap
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig
from demos_ros.core.world.geometry import footprint_sdf, primitive_sdf

MATTRESS_SINK = 0.004
LIE_SIDE_MARGIN = 0.03      # m, a lying body stays this far inside the bed's long sides
SLIDE_FROM = 0.35           # share of sit-to-lie after which the gluteus slides to its lying place
LONG_SIT_HIP_DEG = 102.0    # legs lifted a little above horizontal while turning onto the bed


@dataclass(frozen=True)
class LyingPose:
    t: np.ndarray            # (3,) pelvis
    R: np.ndarray            # (3, 3) root
    local: np.ndarray        # (22, 3, 3) local rotations
    yaw_long: float          # yaw of the long-sitting key pose (facing the foot end)
    bed_prims: tuple         # bed primitives (exact distances for the labels)


def _lying_local() -> np.ndarray:
    local = upper_body(1, 0.0, 0.0, np.deg2rad(10.0), np.deg2rad(10.0), arm_abduction=np.deg2rad(-8.0))[0]
    for j in HIPS:                 # knees slightly up: the heels rest lightly, the back carries
        local[j] = rot_y(np.deg2rad(-10.0))
    for j in KNEES:
        local[j] = rot_y(np.deg2rad(16.0))
    for j in ANKLES:
        local[j] = rot_y(np.deg2rad(25.0))
    return local


def _forward(model: BodyModel, sk: Skeleton, t, R, local) -> np.ndarray:
    T = len(t)
    out = model.forward(BodyParams(t=t, r=R, betas=np.broadcast_to(sk.betas, (T, len(sk.betas))),
                                   body_pose=to_smplx_body_pose(local)))
    return out.vertices.numpy().astype(np.float64)


def _long_sit_local(seated_local: np.ndarray) -> np.ndarray:
    local = seated_local.copy()
    for j in HIPS:
        local[j] = rot_y(np.deg2rad(-LONG_SIT_HIP_DEG))
    for j in KNEES:
        local[j] = rot_y(np.deg2rad(3.0))
    for j in ANKLES:
        local[j] = rot_y(np.deg2rad(20.0))
    return local


def _seated_gluteus(model: BodyModel, sk: Skeleton, parts: dict, seated: SeatedPose):
    """Seated (track, local (22, 3, 3), gluteus centroid world (3,), centroid in the pelvis frame (3,))."""
    tr = _seated_track(sk, seated.t, seated.yaw, seated.stand)
    local, _ = solve_track(tr, sk)
    v = _forward(model, sk, tr.t, tr.R, local)[0]
    g = v[np.asarray(parts["gluteus"])].mean(0)
    return tr, local[0], g, tr.R[0].T @ (g - seated.t)


def fit_lying(model: BodyModel, sk: Skeleton, parts: dict, bed, seated: SeatedPose, near: list) -> LyingPose:
    """Supine pose on ``bed`` (a :class:`~demos_ros.core.world.semantics.Bed`).

    The gluteus stays where it sat (the body rolls back about it), unless the
    head would then come closer than 8 cm to the head end of the bed or a
    part of the body would lie over a long side (then it moves inwards).
    """
    u = np.array([np.cos(bed.yaw), np.sin(bed.yaw)])             # head end -> foot end
    c = np.asarray(bed.center[:2])
    # body axes: x (chest) up, z (head) towards the head end, y = z x x
    bx = np.array([0.0, 0.0, 1.0])
    bz = np.array([-u[0], -u[1], 0.0])
    by = np.cross(bz, bx)
    R = np.stack([bx, by, bz], axis=1)
    local = _lying_local()
    v = _forward(model, sk, np.zeros((1, 3)), R[None], local[None])[0]   # pelvis at the origin
    g_rel = v[np.asarray(parts["gluteus"])].mean(0)
    _, _, g0, _ = _seated_gluteus(model, sk, parts, seated)
    xy = g0[:2] - g_rel[:2]
    head_extent = float(-(v[:, :2] @ u).min())                   # head top towards the head end
    along_min = -0.5 * bed.size[0] + 0.06 + head_extent + 0.08
    along = float((xy - c) @ u)
    xy = xy + max(along_min - along, 0.0) * u
    # across the bed: the whole body on the mattress, LIE_SIDE_MARGIN inside its long sides
    # (a body that sat perched on the edge slides inwards as it lies back)
    side = np.array([-u[1], u[0]])
    lat = (v[:, :2] + xy - c) @ side                             # (V,) across the bed
    room = 0.5 * bed.size[1] - LIE_SIDE_MARGIN
    shift = min(room - lat.max(), 0.0) + max(-room - lat.min(), 0.0)
    if lat.max() - lat.min() > 2.0 * room:                       # narrower than the body: centred
        shift = -0.5 * (lat.max() + lat.min())
    xy = xy + shift * side
    # the back and gluteus rest on the mattress; nothing else over the bed may sink deeper
    # than 1.2 cm (heels, calves); parts beyond the bed's ends (feet of a tall body) do not count
    carry = np.union1d(parts["back"], parts["gluteus"])
    z = bed.height - MATTRESS_SINK - float(v[carry, 2].min())
    w = v + np.array([xy[0], xy[1], z])
    over = np.zeros(len(w), bool)
    for p in near:
        if abs(p.z_range[1] - bed.height) < 0.02 and footprint_sdf(c[None], p)[0] < 0.0:
            over |= footprint_sdf(w[:, :2], p) < 0.0
    if over.any():
        z += max(0.0, bed.height - 0.012 - float(w[over, 2].min()))
    bed_prims = tuple(p for p in near if p.z_range[1] >= bed.height - 0.02 and
                      primitive_sdf(np.array([[c[0], c[1], bed.height - 0.05]]), p)[0] < 0.3)
    yaw_long = float(np.arctan2(u[1], u[0]))
    return LyingPose(np.r_[xy, z], R, local, yaw_long, bed_prims)


def lie_down_track(model: BodyModel, sk: Skeleton, cfg: MotionConfig, seated: SeatedPose,
                   lying: LyingPose, duration: float, parts: dict, contact: AnnotationConfig) -> Track:
    """Sit-to-lie over ``duration`` s (frames after the seated start).

    The root turns and rolls back about the gluteus centroid, so the
    gluteus stays (nearly) still on the bed until the back takes over.
    """
    fps = FPS
    F = max(3, int(round(duration * fps)))
    s = np.arange(F + 1) / F                                     # (F+1,) includes the seated start
    seat_tr, L0, g0, g_rel0 = _seated_gluteus(model, sk, parts, seated)
    L1 = _long_sit_local(L0)
    L2 = lying.local
    R0 = seat_tr.R[0]
    yaw1 = seated.yaw + wrap(lying.yaw_long - seated.yaw)
    R1 = rot_z(np.array(yaw1))
    v2 = _forward(model, sk, lying.t[None], lying.R[None], L2[None])[0]
    g2 = v2[np.asarray(parts["gluteus"])].mean(0)
    g_rel2 = lying.R.T @ (g2 - lying.t)
    A = 0.55                                                     # stage A share
    sa = s / A
    sb = np.clip((s - A) / (1.0 - A), 0.0, 1.0)
    w_legs = minjerk(sa / 0.5)                                   # knees extend first
    w_turn = minjerk((sa - 0.35) / 0.65)                         # then the body turns
    w_b = minjerk(sb)
    n = F + 1
    local = np.empty((n, 22, 3, 3))
    stage_a = s <= A
    for j in range(22):
        wa = w_legs if j in LEG_JOINTS else w_turn
        ka = slerp(np.broadcast_to(L0[j], (n, 3, 3)), np.broadcast_to(L1[j], (n, 3, 3)), wa)
        kb = slerp(np.broadcast_to(L1[j], (n, 3, 3)), np.broadcast_to(L2[j], (n, 3, 3)), w_b)
        local[:, j] = np.where(stage_a[:, None, None], ka, kb)
    Ra = slerp(np.broadcast_to(R0, (n, 3, 3)), np.broadcast_to(R1, (n, 3, 3)), w_turn)
    Rb = slerp(np.broadcast_to(R1, (n, 3, 3)), np.broadcast_to(lying.R, (n, 3, 3)), w_b)
    R = np.where(stage_a[:, None, None], Ra, Rb)
    # pivot: the gluteus centroid moves from its seated to its lying place from the middle of
    # the turn on, slowly (a body perched on the edge shuffles back onto the bed; the gluteus
    # stays below the annotation's contact speed)
    g = g0 + (g2 - g0) * smoothstep((s - SLIDE_FROM) / (1.0 - SLIDE_FROM))[:, None]   # (n, 3) world
    g_rel = g_rel0 + (g_rel2 - g_rel0) * w_b[:, None]            # (n, 3) pelvis frame
    t = g - np.einsum("nij,nj->ni", R, g_rel)
    # keep the gluteus on the bed: its lowest vertex follows its seated -> lying height
    v = _forward(model, sk, t, R, local)
    gl = np.asarray(parts["gluteus"])
    gmin = v[:, gl, 2].min(1)                                    # (n,)
    target = gmin[0] + (gmin[-1] - gmin[0]) * w_b
    dz = target - gmin
    t[:, 2] += dz
    v[..., 2] += dz[:, None]
    # labels from the back's clearance to the bed
    back = v[:, np.asarray(parts["back"])]                       # (n, P, 3)
    d = np.full(back.shape[0] * back.shape[1], np.inf)
    for p in lying.bed_prims:
        np.minimum(d, primitive_sdf(back.reshape(-1, 3), p), out=d)
    frac = (d.reshape(n, -1) < contact.contact_distance).mean(1)
    lying_now = np.maximum.accumulate(frac >= 0.1)
    states = np.where(lying_now, AnchorState.LYING, AnchorState.SITTING).astype(np.int8)
    contact = np.zeros((n, 4), bool)
    contact[:, 2] = True
    contact[:, 3] = lying_now
    contact[0, :2] = True
    tr = Track(t=t, R=R, ankle=np.broadcast_to(seat_tr.ankle[0], (n, 2, 3)).copy(),
               foot_R=np.broadcast_to(seat_tr.foot_R[0], (n, 2, 3, 3)).copy(), toe=np.zeros((n, 2)),
               pole=np.broadcast_to(seat_tr.pole[0], (n, 2, 3)).copy(), local=local,
               ik_weight=np.where(s == 0.0, 1.0, 0.0), states=states,
               phase=np.zeros(n, np.float32), contact=contact)
    return Track(**{k: a[1:] for k, a in tr.__dict__.items()})


def lie_idle_track(sk: Skeleton, cfg: MotionConfig, lying: LyingPose, duration: float,
                   rng: np.random.Generator) -> Track:
    """Lying still (breathing) for ``duration`` s."""
    T = max(1, int(round(duration * FPS)))
    breath = breathing(T, duration, FPS, 0.8, rng)
    local = np.broadcast_to(lying.local, (T, 22, 3, 3)).copy()
    local[:, SPINE2] = lying.local[SPINE2] @ rot_y(breath)
    local[:, SPINE3] = lying.local[SPINE3] @ rot_y(-breath)
    contact = np.zeros((T, 4), bool)
    contact[:, 2:] = True
    z = np.zeros((T, 2, 3))
    return Track(t=np.broadcast_to(lying.t, (T, 3)).copy(), R=np.broadcast_to(lying.R, (T, 3, 3)).copy(),
                 ankle=z, foot_R=np.broadcast_to(np.eye(3), (T, 2, 3, 3)).copy(), toe=np.zeros((T, 2)),
                 pole=z + np.array([1.0, 0.0, 0.0]), local=local, ik_weight=np.zeros(T),
                 states=np.full(T, AnchorState.LYING, np.int8), phase=np.zeros(T, np.float32),
                 contact=contact)
