"""Turning on the spot: small steps that rotate a standing body to a new yaw.

People who must walk off in another direction, or face away from a seat at
the end of a walk, turn on the spot in 2-4 small steps before (after)
walking forwards instead of walking sideways while they turn.  Plan
(vectorised over frames):

* the turn ``delta`` (the short way round) is split into ``n`` equal parts of
  at most ``turn_step_deg``; step ``k`` (1..n) lands one foot at its rest
  place around the pelvis turned by ``k / n`` of the turn; a closing step
  brings the other foot alongside.  The foot on the side of the turn leads
  (turning left: the left foot opens first);
* each step lifts at ``L_k`` and lands ``turn_step_duration`` later
  (``DOUBLE_SUPPORT`` s with both feet down in between); the swinging foot
  moves on a smooth profile, yaws with it and lifts ``LIFT`` at mid-swing;
  stance feet stay planted (no sliding);
* the pelvis stays over the feet (or moves smoothly to ``to_xy`` from the
  first lift to the last heel strike),
  shifts a little towards the stance foot and yaws through the step
  targets (monotone cubic, at rest at both ends).

Labels: LOCOMOTION from the first lift to the last heel strike (one foot
anchored at a time), phase 0 at left and 0.5 at right heel strikes.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from demos_ros.core.constants import FPS
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.skeleton import Skeleton, rot_z
from demos_ros.core.procedural.stand import ELBOW_REST, Stand, smoothstep, stand_at, standing_height, wrap
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState

PREP = 0.2              # s, weight shift before the first turning step
SETTLE = 0.25           # s, after the closing step
DOUBLE_SUPPORT = 0.1    # s, both feet down between two turning steps
LIFT = 0.035            # m, ankle lift at mid-swing
SHIFT = 0.15            # share of the way towards the stance foot the pelvis shifts during a step
DIP = 0.008             # m, the pelvis lowers this much at mid-step (knees soften)


def turn_steps(cfg: MotionConfig, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Foot (m,) (0 left, 1 right) and body-yaw share (m,) in (0, 1] of each step of a turn
    by ``delta`` rad: ``n`` turning steps, then the closing step."""
    n = max(1, int(np.ceil(abs(delta) / np.deg2rad(cfg.turn_step_deg) - 1e-9)))
    lead = 0 if delta > 0 else 1                                     # the foot on the turn's side
    foot = (lead + np.arange(n + 1)) % 2                             # (n+1,) alternating
    share = np.minimum(np.arange(1, n + 2), n) / n                   # (n+1,) ..., 1, 1 (closing)
    return foot, share


def turn_on_spot(sk: Skeleton, cfg: MotionConfig, stand: Stand, yaw: float,
                 to_xy: np.ndarray | None = None) -> tuple[Track, Stand]:
    """Turn ``stand`` on the spot to face ``yaw``; (track, the stand it ends on).

    With ``to_xy (2,)`` the pelvis also moves there over the steps (a step
    or two back onto a seat's standing place while turning away from it; keep
    it short: the feet step at most a few decimetres).  The track's frames are
    at ``(k + 1) / fps`` and start where ``stand`` stands (see the module doc).
    """
    delta = float(wrap(yaw - stand.yaw))
    foot, share = turn_steps(cfg, delta)
    m = len(foot)
    p0 = stand.pelvis_xy(sk)
    p1 = p0 if to_xy is None else np.asarray(to_xy, dtype=np.float64).reshape(2)
    ys = stand.yaw + delta * share                                    # (m,) body yaw after each step
    ps = p0 + (p1 - p0) * share[:, None]                              # (m, 2) pelvis after each step
    targets = [stand_at(sk, ps[k], float(ys[k]), stand.floor) for k in range(m)]
    tau = cfg.turn_step_duration
    lift = PREP + np.arange(m) * (tau + DOUBLE_SUPPORT)              # (m,) s
    land = lift + tau
    T_end = land[-1] + SETTLE
    F = int(np.ceil(T_end * FPS))
    times = (np.arange(F) + 1) / FPS                                  # (F,)

    # feet: planted, or swinging from where they stood to their step's target
    ankle = np.broadcast_to(stand.feet, (F, 2, 3)).copy()             # (F, 2, 3)
    fyaw = np.broadcast_to(stand.feet_yaw, (F, 2)).copy()             # (F, 2)
    contact = np.ones((F, 2), bool)
    shift = np.zeros((F, 2))                                          # pelvis shift towards the stance foot
    dip = np.zeros(F)
    pos = stand.feet.copy()
    pyaw = stand.feet_yaw.astype(np.float64).copy()
    for k in range(m):                                                # a few steps: one pass each
        f = int(foot[k])
        u = (times - lift[k]) / tau                                   # (F,)
        sw = (u > 0.0) & (u < 1.0)
        after = u >= 1.0
        to, to_yaw = targets[k].feet[f], targets[k].feet_yaw[f]
        to_yaw = pyaw[f] + float(wrap(to_yaw - pyaw[f]))
        w = smoothstep(u[sw])[:, None]                                # (S, 1)
        ankle[sw, f] = pos[f] + (to - pos[f]) * w
        ankle[sw, f, 2] += LIFT * np.sin(np.pi * u[sw])
        fyaw[sw, f] = pyaw[f] + (to_yaw - pyaw[f]) * w[:, 0]
        ankle[after, f], fyaw[after, f] = to, to_yaw
        contact[sw, f] = False
        bump = np.sin(np.pi * np.clip(u[sw], 0.0, 1.0)) ** 2          # (S,)
        shift[sw] = SHIFT * (pos[1 - f, :2] - 0.5 * (pos[0, :2] + pos[1, :2])) * bump[:, None]
        dip[sw] = DIP * bump
        pos[f], pyaw[f] = to, to_yaw

    # pelvis: over the feet, yawing through the step targets
    key_t = np.concatenate([[0.0, lift[0]], land, [T_end]])
    key_y = np.concatenate([[stand.yaw, stand.yaw], ys, [ys[-1]]])
    body_yaw = PchipInterpolator(key_t, key_y)(times)                 # (F,)
    move = smoothstep((times - lift[0]) / (land[-1] - lift[0]))       # (F,) one smooth move to p1
    t = np.empty((F, 3))
    t[:, :2] = p0 + (p1 - p0) * move[:, None] + shift
    t[:, 2] = stand.floor + standing_height(sk, cfg) - dip
    R = rot_z(body_yaw)                                               # (F, 3, 3)
    foot_R = rot_z(fyaw)                                              # (F, 2, 3, 3)
    pole = np.stack([np.cos(fyaw), np.sin(fyaw), np.zeros_like(fyaw)], -1)   # (F, 2, 3)

    # labels: one foot anchored at a time from the first lift to the last heel strike
    loco = (times >= lift[0]) & (times < land[-1])
    states = np.where(loco, AnchorState.LOCOMOTION, AnchorState.IDLE).astype(np.int8)
    u_keys = np.cumsum(np.full(m, 0.5)) + (0.0 if foot[0] == 0 else 0.5) - 0.5   # 0 at left strikes
    cyc = np.interp(times, land, u_keys)
    cyc = cyc + np.minimum(times - land[0], 0.0) * 0.5 / (tau + DOUBLE_SUPPORT)
    phase = np.where(loco, np.mod(cyc, 1.0), 0.0).astype(np.float32)
    planned = np.zeros((F, 4), bool)
    planned[:, :2] = contact
    local = upper_body(F, 0.0, 0.0, ELBOW_REST, ELBOW_REST)
    track = Track(t=t, R=R, ankle=ankle, foot_R=foot_R, toe=np.zeros((F, 2)), pole=pole, local=local,
                  ik_weight=np.ones(F), states=states, phase=phase, contact=planned)
    end = stand_at(sk, p1, float(ys[-1]), stand.floor)
    return track, end
