"""One synthesiser tick -> ``BodyFrame``, ``Motion`` and ``nav_msgs/Path`` messages, serialised.

The node publishes these every tick or at a few Hz per body; as message objects they cost
milliseconds in Python (a Motion's 60 BodyFrames 2.6 ms, a Path's 60 PoseStamped ≈ 0.6 ms, built
and serialised: ``bench/messages.py``), so they are written straight to CDR bytes
(:mod:`demos_ros.ros.cdr`), which ``Publisher.publish`` sends as they are and
``rclpy.serialization.deserialize_message`` reads back.

* :func:`body_frame_msgs`: the execution frame of B bodies (a
  :class:`~demos_ros.core.synthesis.synthesiser.SynthesisFrame`), one
  ``BodyFrame`` per body, with joints; the rotations are converted once for
  all bodies (:func:`body_frame_fields`).
* :func:`motion_msg`: the latent buffer S̈_T of one body as a ``Motion`` of
  kind LATENT (frame 0 is the execution frame), its θp decoded by the pose
  prior, through :func:`demos_ros.ros.body_msgs.motion_to_bytes`.
* :func:`path_msg`: the planned route of one body (the pelvis positions of its
  latent buffer, heading along the route) as a ``nav_msgs/Path``.

ROS quaternions are ``(x, y, z, w)``; the core's are ``(w, x, y, z)``.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from builtin_interfaces.msg import Time
from std_msgs.msg import Header

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import BODY_LATENT_DIM, BODY_POSE_DIM, FPS, NUM_HAND_PCA, AnchorState
from demos_ros.core.record import Motion, MotionKind, MotionRecord, phase_steps
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.latent import LatentMotion
from demos_ros.core.synthesis.synthesiser import SynthesisFrame
from demos_ros.ros.body_msgs import motion_to_bytes
from demos_ros.ros.cdr import BodyFrameFields, body_frame_bytes, path_bytes, stamp_ns

__all__ = ["phase_step", "body_frame_fields", "body_frame_msgs", "motion_msg", "path_msg"]


def phase_step(phase: np.ndarray, prev_phase: np.ndarray, state: np.ndarray) -> np.ndarray:
    """(B,) ω: the phase advance since the previous tick on locomotion frames, 0 elsewhere."""
    loco = np.asarray(state) == AnchorState.LOCOMOTION
    return np.where(loco, np.mod(np.asarray(phase, np.float64) - prev_phase, 1.0), 0.0).astype(np.float32)


def body_frame_fields(frame: SynthesisFrame, body_model: BodyModel, omega: np.ndarray,
                      stamp: Time) -> list[BodyFrameFields]:
    """The BodyFrame fields of each body of ``frame`` (one frame each), stamped ``stamp``; ``omega`` (B,) its
    phase steps.  The rotations are converted once for all bodies."""
    B = len(frame.t)
    R = rotations.rot6d_to_matrix(np.asarray(frame.r6, np.float64))                 # (B, 3, 3)
    q = rotations.matrix_to_quaternion(R)[:, [1, 2, 3, 0]]                          # (B, 4) xyzw
    aa = rotations.matrix_to_axis_angle(R).astype(np.float32)                       # (B, 3)
    r6 = rotations.matrix_to_rot6d(R).astype(np.float32)                            # (B, 6) orthonormal
    with torch.no_grad():
        pca = torch.as_tensor(np.asarray(frame.hand, np.float32).reshape(B, 2, NUM_HAND_PCA))
        hand = body_model.hand_pca_to_axis_angle(pca).numpy().reshape(B, 2, -1).astype(np.float32)  # (B, 2, 45)
    pca = pca.numpy()
    body_pose = np.asarray(frame.body_pose, np.float32).reshape(B, BODY_POSE_DIM)    # (B, 63)
    joints = np.asarray(frame.joints, np.float32).reshape(B, -1)                    # (B, 165)
    latent = np.asarray(frame.latent, np.float32)[:, :BODY_LATENT_DIM]
    ns = np.array([stamp_ns(stamp)], np.int64)
    one = lambda a, b: a[b:b + 1]                                                    # noqa: E731  (1, ...)
    return [BodyFrameFields(stamp_ns=ns, frame_index=np.array([int(frame.tick)]), betas=frame.betas[b],
                            t=one(np.asarray(frame.t, np.float64), b), q_xyzw=one(q, b), r6=one(r6, b),
                            axis_angle=one(aa, b), latent=one(latent, b), body_pose=one(body_pose, b),
                            hand_pca=one(pca, b), hand_pose=one(hand, b), joints=one(joints, b),
                            state=np.array([int(frame.state[b])]), phase=np.array([float(frame.phase[b])]),
                            phase_step=np.array([float(omega[b])])) for b in range(B)]


def body_frame_msgs(frame: SynthesisFrame, body_model: BodyModel, omega: np.ndarray, stamp: Time,
                    frame_id: str, body_ids: Sequence[str]) -> list[bytes]:
    """One serialised ``BodyFrame`` per body of ``frame`` (:mod:`demos_ros.ros.cdr`), stamped ``stamp``;
    ``omega`` (B,) its phase steps."""
    return [body_frame_bytes(f, frame_id, body_id)
            for f, body_id in zip(body_frame_fields(frame, body_model, omega, stamp), body_ids)]


def motion_msg(latent: LatentMotion, b: int, betas: np.ndarray, goal_t: np.ndarray, joints_of: BodyJoints,
               body_model: BodyModel, stamp: Time, frame_id: str, body_id: str, tick: int) -> bytes:
    """Body ``b``'s latent buffer S̈_T (K frames, frame 0 = the execution frame at ``stamp``), a serialised
    ``Motion`` (:func:`~demos_ros.ros.body_msgs.motion_to_bytes`)."""
    K = latent.horizon
    pose = np.asarray(latent.pose[b], np.float32)                                   # (K, 56)
    rot = joints_of.rotations(pose)                                                 # (K, 55, 3, 3)
    body_pose = rotations.matrix_to_axis_angle(rot[:, 1:22]).numpy()                # (K, 21, 3)
    hand_pca = pose[:, BODY_LATENT_DIM:].reshape(K, 2, NUM_HAND_PCA)
    with torch.no_grad():
        hand = body_model.hand_pca_to_axis_angle(torch.as_tensor(hand_pca)).numpy()  # (K, 2, 15, 3)
    state = np.argmax(latent.state_prob[b], -1)                                     # (K,)
    phase = np.asarray(latent.phase[b], np.float32)
    rec = MotionRecord(t=latent.t[b].astype(np.float32), r6=latent.r6[b].astype(np.float32),
                       betas=np.asarray(betas, np.float32), body_pose=body_pose, hand_pca=hand_pca,
                       state=state.astype(np.int8), phase=phase, omega=phase_steps(phase, state),
                       body_latent=pose[:, :BODY_LATENT_DIM], fps=FPS, kind="mixed", hand_pose=hand,
                       frame_index=np.arange(tick, tick + K, dtype=np.int64))
    g = goal_t if np.isfinite(goal_t).all() else latent.t[b, -1]
    motion = Motion(frames=rec, goal_t=np.asarray(g), goal_r6=latent.r6[b, -1], goal_state=int(state[-1]),
                    kind=MotionKind.LATENT)
    return motion_to_bytes(motion, stamp, frame_id, body_id)


def path_msg(header: Header, route_t: np.ndarray, rate_hz: float = FPS) -> bytes:
    """``route_t`` (K, 3) pelvis positions as a serialised Path (:mod:`demos_ros.ros.cdr`); pose k stamped
    k / rate_hz after the header, facing along the route."""
    route = np.asarray(route_t, np.float64).reshape(-1, 3)
    K = len(route)
    d = np.diff(route[:, :2], axis=0)                                               # (K-1, 2)
    yaw = np.arctan2(d[:, 1], d[:, 0]) if K > 1 else np.zeros(0)
    yaw = np.concatenate([yaw, yaw[-1:] if K > 1 else [0.0]])                       # (K,)
    q = np.zeros((K, 4))
    q[:, 2], q[:, 3] = np.sin(yaw / 2), np.cos(yaw / 2)                             # xyzw about z
    stamps = stamp_ns(header.stamp) + np.round(np.arange(K) / rate_hz * 1e9).astype(np.int64)   # (K,) k / rate_hz later
    return path_bytes(header.stamp, header.frame_id, route, q, stamps)
