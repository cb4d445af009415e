"""Sit-to-stand as its own motion (not the sit-down played backwards).

People rise from a seat by first bringing the centre of mass over the feet
(``MOTION_FACTS``, "Sitting down / standing up"):

1. **feet back** (``feet_back_duration``, only for a foot further than 1 cm
   from its place): one foot after the other is lifted 3 cm and set down
   just in front of the seat's front edge (heels ``stand_up_heel_gap``
   ahead of it), while the gluteus stays on the seat;
2. **flexion-momentum** (the first ``stand_up_seat_off`` share of
   ``stand_up_duration``): the trunk leans forward to ``stand_up_lean_deg``
   (the pelvis -> neck line from vertical, set through the skeleton's own
   forward kinematics) while the pelvis slides forward on the seat until it
   is ``stand_up_pelvis_ahead`` in front of the heels;
3. **extension**: the pelvis rises to standing height and moves over the
   ankles while the lean returns to upright; the peak lean comes just
   after the buttocks leave the seat.

The feet stay planted from the end of step 1.  Ground truth: SITTING where
the gluteus (a point at its centroid in the pelvis frame) is within the
annotation's contact distance of the seat and slower than its contact
speed (cleaned like the annotator's anchors), IDLE elsewhere; the body
ends standing on the drawn-back feet (the returned :class:`Stand`).
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from demos_ros.core.constants import FPS
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.sit import SEATED_ELBOW, SEATED_LEAN, SEATED_SHOULDER, SEATED_TILT, SeatedPose
from demos_ros.core.procedural.skeleton import NECK, Skeleton, forward_kinematics, rot_y, rot_z
from demos_ros.core.procedural.stand import ELBOW_REST, Stand, minjerk, standing_height, standing_track
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig, clean_anchor

#: share of the forward lean carried by the pelvis (anterior tilt, hip flexion); the spine the rest
ROOT_SHARE = 0.55
#: the gluteus contact the seated pelvis rolls about: this share of the gluteus depth behind
#: the pelvis joint, at the gluteus's lowest point
PIVOT_BACK = 0.4
#: m/s, mean speed of the pelvis sliding forward on the seat before seat-off
SLIDE_SPEED = 0.3
#: m, a foot this close to its drawn-back place stays where it is
FOOT_STILL = 0.01
#: m, height of the arc a drawn-back foot is carried on
FOOT_ARC = 0.03
#: share of the extension phase after seat-off at which the lean peaks
PEAK_AFTER_SEAT_OFF = 0.12
#: rad, arm swing forward at the peak lean (the arms help the forward momentum)
REACH_SHOULDER = np.deg2rad(30.0)
REACH_ELBOW = np.deg2rad(30.0)


def _trunk_lean(sk: Skeleton, R: np.ndarray, local: np.ndarray) -> np.ndarray:
    """(T,) rad, world pelvis -> neck line from vertical, + towards the body's front (x)."""
    _, p = forward_kinematics(sk.rest, local)                       # (T, 22, 3) pelvis frame
    v = np.einsum("tij,tj->ti", R, p[:, NECK] - p[:, 0])            # (T, 3) world
    fwd = R[:, :2, 0] / np.linalg.norm(R[:, :2, 0], axis=1, keepdims=True)
    ahead = np.einsum("tk,tk->t", v[:, :2], fwd)
    return np.arctan2(ahead, v[:, 2])


def _posture(u: np.ndarray, u_peak: float, amp: float):
    """Root pitch (T,), trunk pitch (T,) and the lean command (T,) over STS time ``u``:
    the seated posture fades while the lean rises to ``amp`` at ``u_peak``, then all
    return to upright."""
    up = minjerk(u / u_peak)
    down = 1.0 - minjerk((u - u_peak) / (1.0 - u_peak))
    lean = amp * up * down                                          # (T,)
    seated = np.where(u < u_peak, 1.0 - up, 0.0)
    root = -SEATED_TILT * seated + ROOT_SHARE * lean
    trunk = (SEATED_LEAN + SEATED_TILT) * seated + (1.0 - ROOT_SHARE) * lean
    return root, trunk, lean


def _upper(T: int, trunk: np.ndarray, w_lean: np.ndarray, w_end: np.ndarray) -> np.ndarray:
    """Spine (``trunk`` pitch) and arms: hands on the thighs -> reaching forward with the
    lean (``w_lean`` 0..1..0) -> hanging (``w_end`` 0 -> 1)."""
    rest = 1.0 - w_lean
    shoulder = SEATED_SHOULDER * (1.0 - w_end) * rest + REACH_SHOULDER * w_lean
    elbow = (SEATED_ELBOW * (1.0 - w_end) + ELBOW_REST * w_end) * rest + REACH_ELBOW * w_lean
    return upper_body(T, shoulder, shoulder, elbow, elbow, trunk_pitch=trunk,
                      arm_abduction=np.deg2rad(8.0) * (1.0 - w_end))


def _feet_back(sk: Skeleton, cfg: MotionConfig, seated: SeatedPose) -> np.ndarray:
    """(2, 3) ankles drawn back to just in front of the seat's front edge (never forward)."""
    fwd = np.array([np.cos(seated.yaw), np.sin(seated.yaw)])
    heel_back = 0.015 - float(sk.heel[0])                           # rearmost heel behind the ankle
    s_max = seated.edge + cfg.stand_up_heel_gap + heel_back         # along fwd from the seated pelvis
    feet = seated.stand.feet.copy()
    s = (feet[:, :2] - seated.t[:2]) @ fwd                          # (2,)
    feet[:, :2] -= np.maximum(s - s_max, 0.0)[:, None] * fwd
    return feet


def _feet_track(sk: Skeleton, seated: SeatedPose, feet1: np.ndarray, duration: float) -> Track:
    """Seated, drawing the feet back one after the other (empty when neither moves)."""
    feet0 = seated.stand.feet
    move = np.linalg.norm(feet1[:, :2] - feet0[:, :2], axis=1) > FOOT_STILL   # (2,)
    T = int(round(duration * FPS)) if move.any() else 0
    u = np.arange(1, T + 1) / max(T, 1)                             # (T,)
    windows = ((0.0, 0.7), (0.3, 1.0)) if move.all() else ((0.0, 1.0), (0.0, 1.0))   # one after the other
    ankle = np.broadcast_to(feet0, (T, 2, 3)).copy()
    planted = np.ones((T, 2), bool)
    for f in range(2):
        if not move[f]:
            continue
        a, b = windows[f]
        w = minjerk((u - a) / (b - a))                              # (T,)
        ankle[:, f] = feet0[f] + (feet1[f] - feet0[f]) * w[:, None]
        ankle[:, f, 2] += FOOT_ARC * np.sin(np.pi * w)
        planted[:, f] = (w <= 0.0) | (w >= 1.0)
    R = np.broadcast_to(rot_z(seated.yaw) @ rot_y(-SEATED_TILT), (T, 3, 3)).copy()
    local = upper_body(T, SEATED_SHOULDER, SEATED_SHOULDER, SEATED_ELBOW, SEATED_ELBOW,
                       trunk_pitch=SEATED_LEAN + SEATED_TILT, arm_abduction=np.deg2rad(8.0))
    contact = np.zeros((T, 4), bool)
    contact[:, :2] = planted
    contact[:, 2] = True
    tr = standing_track(np.broadcast_to(seated.t, (T, 3)).copy(), R, seated.stand, local,
                        states=np.full(T, AnchorState.SITTING), contact=contact)
    tr.ankle[:] = ankle
    return tr


def _pelvis_path(u: np.ndarray, u_off: float, p0: np.ndarray, p_off: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """(T, 3) pelvis: slides from ``p0`` to ``p_off`` on the seat by ``u_off`` (C1 through it),
    rises from there to standing ``p1``; at rest at both ends."""
    d_a = np.linalg.norm(p_off[:2] - p0[:2]) / u_off
    d_b = np.linalg.norm(p1[:2] - p_off[:2]) / (1.0 - u_off)
    slope = 2.0 * d_a * d_b / max(d_a + d_b, 1e-9)                  # harmonic mean of the two
    L_a = np.linalg.norm(p_off[:2] - p0[:2])
    L = L_a + np.linalg.norm(p1[:2] - p_off[:2])
    arc = CubicHermiteSpline([0.0, u_off, 1.0], [0.0, L_a, L], [0.0, slope, 0.0])(u)   # (T,)
    out = np.empty((len(u), 3))
    along = np.clip(arc, 0.0, L)
    first = along <= L_a
    wa = np.where(first, along / max(L_a, 1e-9), 1.0)
    wb = np.where(first, 0.0, (along - L_a) / max(L - L_a, 1e-9))
    out[:, :2] = p0[:2] + (p_off[:2] - p0[:2]) * wa[:, None] + (p1[:2] - p_off[:2]) * wb[:, None]
    out[:, 2] = p0[2] + (p1[2] - p0[2]) * minjerk((u - u_off) / (1.0 - u_off))
    return out


def _sitting(sk: Skeleton, seated: SeatedPose, t: np.ndarray, R: np.ndarray,
             contact: AnnotationConfig) -> np.ndarray:
    """(T,) bool: the gluteus (centroid point in the pelvis frame) near the seat and slow."""
    g_rel = np.array([-0.5 * sk.gluteus_back, 0.0, -0.8 * sk.gluteus_drop])
    g = t + np.einsum("tij,j->ti", R, g_rel)                        # (T, 3)
    g_seated = seated.t + (rot_z(seated.yaw) @ rot_y(-SEATED_TILT)) @ g_rel
    gap = seated.gluteus_gap + (g[:, 2] - g_seated[2])
    speed = np.linalg.norm(np.gradient(g, axis=0), axis=1) * FPS
    raw = (gap < contact.contact_distance) & (speed < contact.contact_speed)
    return clean_anchor(raw, contact.anchor_gap_frames, contact.min_anchor_frames)


def stand_up_track(sk: Skeleton, cfg: MotionConfig, seated: SeatedPose, duration: float, lean_deg: float,
                   contact: AnnotationConfig) -> tuple[Track, Stand]:
    """Sit-to-stand from ``seated`` (frames after the seated one): feet back, then
    ``duration`` s of lean and rise (longer where the pelvis slides further than
    ``SLIDE_SPEED`` allows in the flexion phase) to a peak lean of ``lean_deg``;
    (track, the stand it ends on)."""
    feet1 = _feet_back(sk, cfg, seated)
    feet_tr = _feet_track(sk, seated, feet1, cfg.feet_back_duration)
    stand = Stand(feet1, seated.stand.feet_yaw.copy(), seated.yaw, seated.stand.floor)
    fwd = np.array([np.cos(seated.yaw), np.sin(seated.yaw), 0.0])
    heel_s = float(((feet1[:, :2] - seated.t[:2]) @ fwd[:2]).min()) - (0.015 - float(sk.heel[0]))
    # a long slide forward on the seat lengthens the flexion-momentum phase (mean SLIDE_SPEED)
    t_lean = max(cfg.stand_up_seat_off * duration, (heel_s + cfg.stand_up_pelvis_ahead) / SLIDE_SPEED)
    t_rise = (1.0 - cfg.stand_up_seat_off) * duration
    T = max(4, int(round((t_lean + t_rise) * FPS)))
    u = np.arange(1, T + 1) / T                                     # (T,) after the seated frame
    u_off = t_lean / (t_lean + t_rise)
    u_peak = u_off + PEAK_AFTER_SEAT_OFF * (1.0 - u_off)
    # the lean command that gives lean_deg of the pelvis -> neck line at the peak (secant steps)
    target = np.deg2rad(lean_deg)
    amp, lo = target, None
    w_end = minjerk((u - u_peak) / (1.0 - u_peak))
    for _ in range(3):
        root, trunk, lean = _posture(u, u_peak, amp)
        R = rot_z(np.full(T, seated.yaw)) @ rot_y(root)
        local = _upper(T, trunk, lean / max(amp, 1e-9), w_end)
        got = float(_trunk_lean(sk, R, local).max())
        if abs(got - target) < np.deg2rad(0.3):
            break
        if lo is None:
            lo = (amp, got)
            amp = amp * target / max(got, 1e-3)
        else:
            (a0, g0), lo = lo, (amp, got)
            amp = amp + (target - got) * (amp - a0) / (got - g0 if abs(got - g0) > 1e-6 else 1e-6)
    # the pelvis rolls forward over the ischia: while seated it turns about the gluteus contact
    # (PIVOT in the pelvis frame), which stays on the seat; the roll fades out as the body rises
    R_seat = rot_z(seated.yaw) @ rot_y(-SEATED_TILT)
    pivot = np.array([-PIVOT_BACK * sk.gluteus_back, 0.0, -sk.gluteus_drop])
    roll = R_seat @ pivot - np.einsum("tij,j->ti", R, pivot)        # (T, 3)
    w_rise = minjerk((u - u_off) / (1.0 - u_off))
    roll *= (1.0 - w_rise)[:, None]
    k_off = min(int(round(u_off * T)), T - 1)
    s_off = max(heel_s + cfg.stand_up_pelvis_ahead - float(roll[k_off, :2] @ fwd[:2]), 0.0)
    p_off = seated.t + s_off * fwd
    p1 = np.r_[stand.pelvis_xy(sk), stand.floor + standing_height(sk, cfg)]
    t = _pelvis_path(u, u_off, seated.t, p_off, p1) + roll
    sitting = _sitting(sk, seated, t, R, contact)
    # the gluteus anchor ends for good at seat-off: a later slow frame near the seat is not sitting
    off = np.flatnonzero(t[:, 2] > seated.t[2] + 0.005)
    if len(off):
        sitting[off[0]:] = False
    states = np.where(sitting, AnchorState.SITTING, AnchorState.IDLE)
    c = np.ones((T, 4), bool)
    c[:, 2] = sitting
    c[:, 3] = False
    rise = standing_track(t, R, stand, local, states=states, contact=c)
    return Track.concat([feet_tr, rise]) if len(feet_tr) else rise, stand
