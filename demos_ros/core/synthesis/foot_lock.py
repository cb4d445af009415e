"""Foot locking (beyond the paper): a planted foot stays where it was put down.

The no-skating translation (:mod:`.no_skating`) moves the whole body to hold one anchored part,
κ of the way per tick; where the networks' legs slide under a moving pelvis, or both feet are
down and move apart, a root offset cannot hold them.  This step re-poses the legs of the output
frame instead, as character animation does:

* **Lock.**  A foot locks while the execution frame stands or walks (IDLE, LOCOMOTION), its foot
  joint (the ball, SMPL-X ``left_foot`` / ``right_foot``) is within ``height_margin`` of its
  standing height over the perceived floor, and the networks' ball moved at most
  ``engage_step`` horizontally since the previous tick.  The lock point is where the output
  ball is at that tick, at its standing height over the floor (a sunken foot is lifted out).
  A ball more than ``max_below`` under the surface the elevation graph has there (a table or
  shelf top over the foot's cell) is not over its floor: it neither locks nor is lifted.
* **Hold.**  While locked the leg is turned so that the ball stays at the lock point: the ankle
  target is the networks' ankle moved by the ball's correction (the foot keeps the networks'
  orientation, so a heel rising about the ball is kept), the knee is flexed about its own axis
  (SMPL-X knee x) to the hip–ankle distance of the target, on the branch it is on, and the leg
  is turned about the hip onto the target (the shortest rotation); the ankle's local rotation
  is recomputed so that the foot's world orientation stays.  Out of reach, the leg points at
  the target at full length.
* **Let go.**  The lock ends when the networks' ball rises above the margin, moves farther than
  ``release_distance`` from the lock point, or the state changes.  The output ball then moves
  back to the networks' at most ``chase_step`` a frame, lifted on an arc (up to
  ``step_height``, half its way at most): a foot left behind on the floor is stepped to the
  networks' foot, not dragged.  It locks again only once it is back.
* **No jumps.**  With ``loop.max_joint_step`` set, a re-posed leg whose knee, ankle or ball would
  step farther than that (or than the networks' own leg did) from the previous output frame
  takes half of the new correction and half of the last tick's, else the last tick's: near full
  reach the IK can swing a knee twice as far as the ball moves.

Only the output frame is changed (its ``body_pose`` and the leg joints); the latent buffer and
θp stay the networks', so the published ``body_pose`` is θp decoded with the legs re-posed.
Pure numpy over (B, 2) legs, no loop over bodies.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.body.model import R_WORLD_FROM_SMPLX
from demos_ros.core.constants import AnchorState

__all__ = ["FootLockConfig", "FootLock", "leg_ik"]

HIP = np.array([JOINT_INDEX["left_hip"], JOINT_INDEX["right_hip"]])
KNEE = np.array([JOINT_INDEX["left_knee"], JOINT_INDEX["right_knee"]])
ANKLE = np.array([JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]])
BALL = np.array([JOINT_INDEX["left_foot"], JOINT_INDEX["right_foot"]])


@dataclass(frozen=True)
class FootLockConfig:
    """Settings of the foot lock (not in the paper)."""

    enabled: bool = True
    height_margin: float = 0.015    # m, a ball within this of its standing height over the floor may lock
    engage_step: float = 0.025      # m, ... when the networks' ball moved at most this since the last tick
    release_distance: float = 0.12  # m, the networks' ball this far from the lock point lets it go
    chase_step: float = 0.08        # m, the most a let-go ball moves a frame on its way back to the networks'
    step_height: float = 0.05       # m, the most it is lifted on that way (half its way, at most)
    max_below: float = 0.25         # m, a ball farther below the perceived surface under it is not over its
    # floor (a table, shelf or seat top): it neither locks there nor is lifted to it

    def __post_init__(self) -> None:
        for name in ("height_margin", "engage_step", "release_distance", "chase_step", "step_height", "max_below"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"FootLockConfig.{name} must be > 0 m, got {v!r}")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angle (...)`` about unit ``axis (..., 3)`` (Rodrigues' formula,
    written out: 31 µs for 2 legs against 60 µs through the generic numpy/torch converter)."""
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    K = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2)
    return c * np.eye(3) + s * K + (1.0 - c) * axis[..., :, None] * axis[..., None, :]


def _rot_x(angle: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations by ``angle (...)`` about x."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)], -2)


def leg_ik(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, knee_axis: np.ndarray,
           target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two-bone IK of legs (..., 3) in the world: the knee flexes by ``phi`` about ``knee_axis``
    (unit, the knee's flexion axis, flexion +), then the leg turns by ``R_hip`` about the hip.

    Returns ``phi (...)``, ``R_hip (..., 3, 3)`` (world, applied after the flexion) and the new
    knee and ankle positions (..., 3).  The knee stays on the branch it is on (flexed for any
    human pose; a hyperextended one stays so, it is not flipped) at the hip-target distance,
    clipped to what the thigh and shank can span.
    """
    u, v = knee - hip, ankle - knee                                     # thigh, shank
    a, b = np.linalg.norm(u, axis=-1), np.linalg.norm(v, axis=-1)
    n = knee_axis
    nu, nv = np.sum(n * u, -1), np.sum(n * v, -1)
    P = np.sum(u * v, -1) - nu * nv                                     # u_p . v_p in the plane normal to n
    S = np.sum(n * np.cross(u, v), -1)                                  # n . (u_p x v_p)
    bend = np.arctan2(S, P)                                             # signed bend, flexion +
    R = np.maximum(np.hypot(P, S), 1e-12)
    d = np.linalg.norm(target - hip, axis=-1)
    E = 0.5 * (d * d - a * a - b * b) - nu * nv                         # R cos(bend') = E
    alpha = np.arccos(np.clip(E / R, -1.0, 1.0))                        # |new bend|
    phi = np.where(bend >= 0.0, alpha, -alpha) - bend                   # on the branch the knee is on
    ankle_f = knee + np.einsum("...ij,...j->...i", _rodrigues(n, phi), v)
    w1, w2 = ankle_f - hip, target - hip
    axis = np.cross(w1, w2)
    angle = np.arctan2(np.linalg.norm(axis, axis=-1), np.sum(w1 * w2, -1))
    R_hip = _rodrigues(_unit(axis), angle)
    knee_n = hip + np.einsum("...ij,...j->...i", R_hip, u)
    ankle_n = hip + np.einsum("...ij,...j->...i", R_hip, w1)
    return phi, R_hip, knee_n, ankle_n


class FootLock:
    """The lock state of B bodies' two feet, applied to each output frame (module docstring)."""

    def __init__(self, cfg: FootLockConfig, batch: int) -> None:
        self.cfg = cfg
        self.locked = np.zeros((batch, 2), bool)
        self.point = np.zeros((batch, 2, 3))           # world lock point of the ball
        self.chasing = np.zeros((batch, 2), bool)      # let go, on its way back to the networks' ball
        self.reach = np.zeros((batch, 2))              # m, horizontal way back when it was let go
        self._prev_ball: Optional[np.ndarray] = None   # (B, 2, 3) the networks' balls at the last tick
        self._prev_out: Optional[np.ndarray] = None    # (B, 2, 3) the output balls at the last tick
        self._delta: Optional[np.ndarray] = None       # (B, 2, 3) the correction applied at the last tick
        self._prev_joints: Optional[np.ndarray] = None  # (B, 55, 3) the output joints at the last tick
        self._prev_raw: Optional[np.ndarray] = None     # (B, 55, 3) the networks' joints at the last tick

    def correction(self, ball: np.ndarray, state: np.ndarray, floor: Callable[[np.ndarray], np.ndarray],
                   ball_height: np.ndarray) -> np.ndarray:
        """(B, 2, 3) world offset of each output ball from the networks' ``ball (B, 2, 3)``, and the
        lock state advanced by one tick.  ``floor`` maps xy (N, 2) to the perceived floor height
        (NaN unknown); ``ball_height (B,)`` is the standing height of the balls over the floor."""
        c = self.cfg
        B = len(ball)
        prev_out = ball if self._prev_out is None else self._prev_out
        h = ball[..., 2] - np.asarray(floor(ball[..., :2].reshape(-1, 2)), np.float64).reshape(B, 2)
        h = np.where(h >= -c.max_below, h, np.nan)                          # far below: that surface is no floor
        low = h <= ball_height[:, None] + c.height_margin                   # NaN (unknown floor) compares False
        st = np.asarray(state)
        standing = ((st == AnchorState.IDLE) | (st == AnchorState.LOCOMOTION))[:, None]
        drift = np.linalg.norm(ball[..., :2] - self.point[..., :2], axis=-1)
        release = self.locked & (~low | ~standing | (drift > c.release_distance))
        self.locked &= ~release
        self.chasing |= release
        self.reach = np.where(release, drift, self.reach)
        # a let-go ball moves towards the networks' at most chase_step a frame, lifted on an arc
        gap = ball - prev_out                                                # (B, 2, 3)
        g = np.linalg.norm(gap[..., :2], axis=-1)                            # (B, 2) horizontal way left
        move = np.minimum(g, c.chase_step)
        done = 1.0 - np.clip((g - move) / np.maximum(self.reach, 1e-9), 0.0, 1.0)   # share of the way after it
        lift = np.minimum(c.step_height, 0.5 * self.reach) * np.sin(np.pi * done)
        step = np.zeros_like(gap)
        step[..., :2] = gap[..., :2] * (move / np.maximum(g, 1e-12))[..., None]
        chased = prev_out + step
        stand_z = np.fmax(ball[..., 2], ball[..., 2] - h + ball_height[:, None])    # not below the floor (NaN: as is)
        chased[..., 2] = np.clip(stand_z + lift, prev_out[..., 2] - c.chase_step, prev_out[..., 2] + c.chase_step)
        arrived = self.chasing & (g <= c.chase_step)
        out = np.where(self.locked[..., None], self.point, np.where(self.chasing[..., None], chased, ball))
        out = np.where(arrived[..., None], ball, out)
        self.chasing &= ~arrived
        if self._prev_ball is not None:
            slow = np.linalg.norm(ball[..., :2] - self._prev_ball[..., :2], axis=-1) <= c.engage_step
            engage = ~self.locked & ~self.chasing & low & standing & slow
            planted = out.copy()
            planted[..., 2] = ball[..., 2] - h + ball_height[:, None]           # on the floor, at standing height
            self.point = np.where(engage[..., None], planted, self.point)       # where the output ball is
            self.locked |= engage
        self._prev_ball, self._prev_out = ball.copy(), out.copy()
        return out - ball

    def apply(self, joints: np.ndarray, body_pose: np.ndarray, r6: np.ndarray, state: np.ndarray,
              floor: Callable[[np.ndarray], np.ndarray], ball_height: np.ndarray,
              max_step: Optional[float] = None) -> tuple[np.ndarray, np.ndarray]:
        """The output frame's ``joints (B, 55, 3)`` and ``body_pose (B, 21, 3)`` (axis-angle, SMPL-X
        local) with locked and returning feet re-posed; the arrays as given where no foot is.

        ``max_step`` (m): a re-posed leg whose knee, ankle or ball would step farther than this
        (or than the networks' own leg did) from the previous output takes half of the new
        correction and half of the last tick's, else the last tick's (the IK can swing a knee
        farther than the ball moves)."""
        raw_ball = joints[:, BALL]
        delta = self.correction(raw_ball, state, floor, ball_height)           # (B, 2, 3) wanted
        prev_delta = np.zeros_like(delta) if self._delta is None else self._delta
        move = (np.linalg.norm(delta, axis=-1) > 1e-6) | (np.linalg.norm(prev_delta, axis=-1) > 1e-6)
        prev_raw, self._prev_raw = self._prev_raw, joints
        if not move.any():
            self._delta, self._prev_joints = delta, joints
            return joints, body_pose
        b, f = np.nonzero(move)                                               # the legs to re-pose
        dtype = np.asarray(body_pose).dtype
        pose64 = np.array(body_pose, np.float64)                              # written below
        legs = _Legs(joints, pose64, r6, b, f)
        d = delta[b, f]
        knee_n, ankle_n, aa = legs.solve(d)
        if max_step is not None and self._prev_joints is not None and prev_raw is not None:
            prev = np.stack([self._prev_joints[b, J[f]] for J in (KNEE, ANKLE, BALL)], 1)    # (L, 3, 3) output
            raw_legs = np.stack([joints[b, J[f]] - prev_raw[b, J[f]] for J in (KNEE, ANKLE, BALL)], 1)

            def leg_step(kn, an):
                return np.linalg.norm(np.stack([kn, an, an + legs.foot], 1) - prev, axis=-1).max(1)
            bound = np.maximum(max_step, np.linalg.norm(raw_legs, axis=-1).max(1))   # the networks' own step
            for share in (0.5, 0.0):
                bad = leg_step(knee_n, ankle_n) > bound + 1e-9
                if not bad.any():
                    break
                d[bad] = share * delta[b, f][bad] + (1.0 - share) * prev_delta[b, f][bad]
                knee_n[bad], ankle_n[bad], aa[bad] = legs.solve(d[bad], bad)
        joints = np.array(joints)
        for k, J in enumerate((HIP, KNEE, ANKLE)):
            pose64[b, J[f] - 1] = aa[:, k]
        joints[b, KNEE[f]] = knee_n
        joints[b, ANKLE[f]] = ankle_n
        joints[b, BALL[f]] = ankle_n + legs.foot
        applied = np.zeros_like(delta)
        applied[b, f] = d
        self._delta, self._prev_joints = applied, joints
        self._prev_out = raw_ball + applied                                   # where the output balls are
        return joints, pose64.astype(dtype)


class _Legs:
    """Legs ``(b, f)`` (body, side) of one frame, re-posed by :func:`leg_ik` for ball offsets."""

    def __init__(self, joints, body_pose, r6, b, f) -> None:
        idx = np.stack([HIP[f], KNEE[f], ANKLE[f]], 1) - 1                     # (L, 3) body_pose rows
        R = np.asarray(rotations.axis_angle_to_matrix(body_pose[b[:, None], idx]))   # (L, 3, 3, 3) local
        self.R_hip, self.R_knee, R_ank = R[:, 0], R[:, 1], R[:, 2]
        self.A = np.asarray(rotations.rot6d_to_matrix(np.asarray(r6, np.float64)))[b] @ R_WORLD_FROM_SMPLX
        self.W_knee = self.A @ self.R_hip @ self.R_knee
        self.W_ank = self.W_knee @ R_ank
        self.hip, self.knee, self.ankle = (joints[b, J[f]] for J in (HIP, KNEE, ANKLE))
        self.foot = joints[b, BALL[f]] - self.ankle                           # (L, 3) ankle -> ball, kept

    def solve(self, d: np.ndarray, rows=slice(None)):
        """New knees (n, 3), ankles (n, 3) and axis-angle (hip, knee, ankle) (n, 3, 3) of legs
        ``rows`` with their balls moved by ``d (n, 3)``."""
        A, R_hip, R_knee = self.A[rows], self.R_hip[rows], self.R_knee[rows]
        phi, Rh, knee_n, ankle_n = leg_ik(self.hip[rows], self.knee[rows], self.ankle[rows],
                                          self.W_knee[rows][:, :, 0], self.ankle[rows] + d)
        Rx = _rot_x(phi)
        R_hip_n = np.swapaxes(A, -1, -2) @ Rh @ A @ R_hip
        R_knee_n = R_knee @ Rx
        R_ank_n = np.swapaxes(A @ R_hip_n @ R_knee_n, -1, -2) @ self.W_ank[rows]   # the foot keeps its orientation
        return knee_n, ankle_n, np.asarray(rotations.matrix_to_axis_angle(np.stack([R_hip_n, R_knee_n, R_ank_n], 1)))
