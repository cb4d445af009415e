"""``demos_ros/msg/BodyFrame`` and ``Motion`` <-> core arrays.

Read/write pairs around the two message types: ``frames_to_msgs`` /
``msgs_to_frames`` and ``motion_to_msg`` / ``msg_to_motion``.  Rotations are
converted once per call for all frames (batched); only the per-message field
assignment loops over frames, which the message API requires.

ROS quaternions are ``(x, y, z, w)``; ``demos_ros.core.rotations`` uses
``(w, x, y, z)``: the reordering happens here and nowhere else.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose

from demos_ros.core import rotations
from demos_ros.core.frames import BodyFrames, Motion
from demos_ros.msg import BodyFrame as BodyFrameMsg
from demos_ros.msg import Motion as MotionMsg

_NSEC = 1_000_000_000


def _pose(t: np.ndarray, q_wxyz: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in t)
    w, x, y, z = (float(v) for v in q_wxyz)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = x, y, z, w
    return pose


def _pose_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(t (3,), r6 (6,)) of a Pose; the quaternion is normalised first."""
    t = np.array([pose.position.x, pose.position.y, pose.position.z], np.float64)
    o = pose.orientation
    q = np.array([o.w, o.x, o.y, o.z], np.float64)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-9:
        raise ValueError(f"pose orientation {q.tolist()} (w, x, y, z) is not a rotation: zero or non-finite quaternion")
    r6 = rotations.matrix_to_rot6d(rotations.quaternion_to_matrix(q / n))
    return t, r6


def add_time(stamp: Time, seconds: float) -> Time:
    """``stamp + seconds`` as a new ``builtin_interfaces/Time``."""
    ns = stamp.sec * _NSEC + stamp.nanosec + int(round(seconds * _NSEC))
    return Time(sec=ns // _NSEC, nanosec=ns % _NSEC)


def frames_to_msgs(
    frames: BodyFrames,
    stamp: Time,
    frame_id: str,
    body_id: str,
    frame_rate: float = 30.0,
) -> list[BodyFrameMsg]:
    """One ``BodyFrame`` message per frame; frame i is stamped ``stamp + i / frame_rate``."""
    T = len(frames)
    R = rotations.rot6d_to_matrix(frames.r6.astype(np.float64))       # (T, 3, 3)
    aa = rotations.matrix_to_axis_angle(R).astype(np.float32)         # (T, 3)
    q = rotations.matrix_to_quaternion(R)                              # (T, 4) wxyz
    r6 = rotations.matrix_to_rot6d(R).astype(np.float32)              # (T, 6) orthonormalised
    body_pose = frames.body_pose.reshape(T, 63)                        # (T, 21*3)
    hand_pose = frames.hand_pose.reshape(T, 2, 45)                     # (T, 2, 15*3)
    joints = None if frames.joints is None else frames.joints.reshape(T, -1)  # (T, 165)
    msgs = []
    for i in range(T):
        m = BodyFrameMsg()
        m.header.stamp = add_time(stamp, i / frame_rate)
        m.header.frame_id = frame_id
        m.body_id = body_id
        m.frame_index = int(frames.frame_index[i])
        m.betas = frames.betas
        m.root_pose = _pose(frames.t[i], q[i])
        m.root_orient_6d = r6[i]
        m.root_orient_axis_angle = aa[i]
        m.body_pose_latent = frames.body_latent[i]
        m.body_pose = body_pose[i]
        m.left_hand_pca = frames.hand_pca[i, 0]
        m.right_hand_pca = frames.hand_pca[i, 1]
        m.left_hand_pose = hand_pose[i, 0]
        m.right_hand_pose = hand_pose[i, 1]
        if joints is not None:
            m.joints = joints[i].tolist()
        m.state = int(frames.state[i])
        m.phase = float(frames.phase[i])
        m.phase_step = float(frames.phase_step[i])
        msgs.append(m)
    return msgs


def msgs_to_frames(msgs: Sequence[BodyFrameMsg]) -> BodyFrames:
    """Stack ``BodyFrame`` messages of one body into :class:`BodyFrames`.

    Root position comes from ``root_pose.position`` and orientation from
    ``root_orient_6d`` (the native representation).  ``joints`` is kept only
    when every message carries all 55 joints.  Raises ``ValueError`` (a
    :class:`~demos_ros.core.frames.BodyFrameError`) on empty input or bad values.
    """
    if len(msgs) == 0:
        raise ValueError("msgs_to_frames: no BodyFrame messages given")
    T = len(msgs)
    stack = lambda get: np.stack([np.asarray(get(m), np.float32) for m in msgs])  # noqa: E731
    joints = None
    if all(len(m.joints) == 55 * 3 for m in msgs):
        joints = stack(lambda m: m.joints).reshape(T, 55, 3)
    return BodyFrames(
        t=stack(lambda m: (m.root_pose.position.x, m.root_pose.position.y, m.root_pose.position.z)),
        r6=stack(lambda m: m.root_orient_6d),
        betas=np.asarray(msgs[0].betas, np.float32),
        body_latent=stack(lambda m: m.body_pose_latent),
        body_pose=stack(lambda m: m.body_pose).reshape(T, 21, 3),
        hand_pca=stack(lambda m: (m.left_hand_pca, m.right_hand_pca)),
        hand_pose=stack(lambda m: (m.left_hand_pose, m.right_hand_pose)).reshape(T, 2, 15, 3),
        state=np.array([m.state for m in msgs]),
        phase=np.array([m.phase for m in msgs], np.float32),
        phase_step=np.array([m.phase_step for m in msgs], np.float32),
        frame_index=np.array([m.frame_index for m in msgs]),
        joints=joints,
    )


def motion_to_msg(motion: Motion, stamp: Time, frame_id: str, body_id: str) -> MotionMsg:
    """A ``Motion`` message; its frames are stamped from ``stamp`` at ``motion.frame_rate``."""
    msg = MotionMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.body_id = body_id
    msg.kind = int(motion.kind)
    msg.frame_rate = float(motion.frame_rate)
    msg.frames = frames_to_msgs(motion.frames, stamp, frame_id, body_id, motion.frame_rate)
    R_goal = rotations.rot6d_to_matrix(motion.goal_r6.astype(np.float64))
    msg.goal = _pose(motion.goal_t, rotations.matrix_to_quaternion(R_goal))
    msg.goal_state = int(motion.goal_state)
    return msg


def msg_to_motion(msg: MotionMsg) -> Motion:
    """The core :class:`Motion` of a ``Motion`` message."""
    goal_t, goal_r6 = _pose_arrays(msg.goal)
    return Motion(
        frames=msgs_to_frames(msg.frames),
        goal_t=goal_t,
        goal_r6=goal_r6,
        goal_state=msg.goal_state,
        kind=msg.kind,
        frame_rate=msg.frame_rate,
    )
