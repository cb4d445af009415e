"""Standing: the state between activities and the idle track (sway, breathing).

A :class:`Stand` is where a standing body is: both ankles (flat feet) on
the floor, their yaws and the body yaw.  The pelvis stands over the ankles
(their midpoint, shifted by the rest ankle offset) at ``standing_height``:
the rest pelvis height lowered by a slight knee flexion so the IK never
locks the knee.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.ik import distance_for_knee_angle
from demos_ros.core.procedural.skeleton import L_ANKLE, L_HIP, L_KNEE, Skeleton, rot_z
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.upper import upper_body
from demos_ros.core.states.anchor_state import AnchorState

#: rad, elbow flexion of relaxed hanging arms
ELBOW_REST = np.deg2rad(12.0)


def smoothstep(u: np.ndarray) -> np.ndarray:
    """C1 ease 0 -> 1 on [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def minjerk(u: np.ndarray) -> np.ndarray:
    """C2 ease 0 -> 1 on [0, 1] (clipped outside)."""
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u)


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles into (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2.0 * np.pi)


@dataclass(frozen=True)
class Stand:
    """A standing body: ankles (2, 3) world (left, right), foot yaws (2,), body yaw."""

    feet: np.ndarray
    feet_yaw: np.ndarray
    yaw: float
    floor: float

    def pelvis_xy(self, sk: Skeleton) -> np.ndarray:
        """(2,) pelvis position over the feet."""
        mid = self.feet[:, :2].mean(0)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        ax = sk.rest[L_ANKLE, 0]
        return mid - ax * np.array([c, s])


def standing_height(sk: Skeleton, cfg: MotionConfig) -> float:
    """Pelvis height above the floor of a standing body (knees at knee_stand_deg)."""
    u1 = sk.rest[L_KNEE] - sk.rest[L_HIP]
    u2 = sk.rest[L_ANKLE] - sk.rest[L_KNEE]
    d0 = np.linalg.norm(u1 + u2)
    d = distance_for_knee_angle(u1, u2, np.array([np.deg2rad(cfg.knee_stand_deg)]))[0]
    return sk.pelvis_height - (d0 - d)


def stand_at(sk: Skeleton, xy, yaw: float, floor: float) -> Stand:
    """A :class:`Stand` with the pelvis over ``xy`` facing ``yaw`` (rest stance width)."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    feet = []
    for j in (L_ANKLE, L_ANKLE + 1):
        off = R @ sk.rest[j, :2]
        feet.append([xy[0] + off[0], xy[1] + off[1], floor + sk.ankle_height])
    return Stand(np.array(feet), np.array([yaw, yaw]), float(yaw), float(floor))


def breathing(T: int, duration: float, fps: float, amplitude_deg: float, rng: np.random.Generator) -> np.ndarray:
    """(T,) trunk breathing angle (rad) at 0.2-0.3 Hz, faded in and out (0 at both ends)."""
    tt = (np.arange(T) + 1) / fps                                     # (T,) s
    env = np.sin(np.pi * tt / (duration + 1.0 / fps)) ** 2            # 0 at both ends
    return np.deg2rad(amplitude_deg) * env * np.sin(2 * np.pi * rng.uniform(0.2, 0.3) * tt + rng.uniform(0, 6.3))


def idle_track(sk: Skeleton, cfg: MotionConfig, stand: Stand, duration: float,
               rng: np.random.Generator) -> Track:
    """Standing still for ``duration`` s: feet planted, small sway and breathing.

    Sway and breathing start and end at zero so the track joins any other
    standing track without a jump.
    """
    fps = FPS
    T = max(1, int(round(duration * fps)))
    tt = (np.arange(T) + 1) / fps                                     # (T,) s
    env = np.sin(np.pi * tt / (duration + 1.0 / fps)) ** 2            # 0 at both ends
    f_sway = rng.uniform(0.15, 0.3)
    f_breath = rng.uniform(0.2, 0.3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    sway_x = 0.008 * env * np.sin(2 * np.pi * f_sway * tt + ph[0])
    sway_y = 0.010 * env * np.sin(2 * np.pi * 0.7 * f_sway * tt + ph[1])
    breath = np.deg2rad(1.0) * env * np.sin(2 * np.pi * f_breath * tt + ph[2])
    c, s = np.cos(stand.yaw), np.sin(stand.yaw)
    p = stand.pelvis_xy(sk)
    t = np.empty((T, 3))
    t[:, 0] = p[0] + c * sway_x - s * sway_y
    t[:, 1] = p[1] + s * sway_x + c * sway_y
    t[:, 2] = stand.floor + standing_height(sk, cfg) - 0.3 * np.abs(sway_y)
    R = np.broadcast_to(rot_z(stand.yaw), (T, 3, 3)).copy()
    return standing_track(t, R, stand, upper_body(T, 0.0, 0.0, ELBOW_REST, ELBOW_REST, trunk_pitch=breath))


def standing_track(t: np.ndarray, R: np.ndarray, stand: Stand, local: np.ndarray,
                   states=None, contact=None) -> Track:
    """Track with both feet planted flat at ``stand`` (IDLE unless ``states`` given)."""
    T = len(t)
    feet_R = np.stack([rot_z(stand.feet_yaw[0]), rot_z(stand.feet_yaw[1])])   # (2, 3, 3)
    pole = np.stack([[np.cos(y), np.sin(y), 0.0] for y in stand.feet_yaw])    # (2, 3)
    if contact is None:
        contact = np.zeros((T, 4), bool)
        contact[:, :2] = True
    return Track(
        t=t, R=R,
        ankle=np.broadcast_to(stand.feet, (T, 2, 3)).copy(),
        foot_R=np.broadcast_to(feet_R, (T, 2, 3, 3)).copy(),
        toe=np.zeros((T, 2)),
        pole=np.broadcast_to(pole, (T, 2, 3)).copy(),
        local=local, ik_weight=np.ones(T),
        states=(np.full(T, AnchorState.IDLE, np.int8) if states is None else states.astype(np.int8)),
        phase=np.zeros(T, np.float32), contact=contact)


def standing_frame(sk: Skeleton, cfg: MotionConfig, stand: Stand) -> Track:
    """One frame of quiet standing on ``stand`` (what idle tracks start and end with)."""
    p = stand.pelvis_xy(sk)
    t = np.array([[p[0], p[1], stand.floor + standing_height(sk, cfg)]])
    return standing_track(t, rot_z(np.array([stand.yaw])), stand,
                          upper_body(1, 0.0, 0.0, ELBOW_REST, ELBOW_REST))
