"""``demos_ros/msg/BodyFrame`` and ``Motion`` <-> :class:`~demos_ros.core.record.MotionRecord`.

Read/write pairs around the two message types: ``frames_to_msgs`` /
``msgs_to_frames`` (one message per record frame) and ``motion_to_msg`` /
``msg_to_motion``.  A record to publish needs the pose latent θp, the decoded
hand pose (``record.hand_pose``; :func:`demos_ros.core.body.sequence.with_decoded`
adds it) and no invalid frame (``BodyFrame`` has no invalid state); ``joints``
are sent when the record has them.  Rotations are converted once per call for
all frames (batched, :func:`record_fields`); only the per-message field
assignment loops over frames, which the message API requires.
:func:`motion_to_bytes` writes the same Motion serialised, without message
objects (:mod:`demos_ros.ros.cdr`), for publishers on a 30 Hz tick.

ROS quaternions are ``(x, y, z, w)``; ``demos_ros.core.rotations`` uses
``(w, x, y, z)``: the reordering happens here and nowhere else.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose

from demos_ros.core import rotations
from demos_ros.core.constants import BODY_POSE_DIM, FPS, NUM_BODY_JOINTS, NUM_HAND_JOINTS, NUM_JOINTS, AnchorState
from demos_ros.core.record import Motion, MotionRecord, RecordError
from demos_ros.msg import BodyFrame as BodyFrameMsg
from demos_ros.msg import Motion as MotionMsg
from demos_ros.ros.cdr import BodyFrameFields, motion_bytes, stamp_ns

_NSEC = 1_000_000_000


def _pose(t: np.ndarray, q_wxyz: np.ndarray) -> Pose:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in t)
    w, x, y, z = (float(v) for v in q_wxyz)
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = x, y, z, w
    return pose


class PoseMessageError(ValueError):
    """A ``geometry_msgs/Pose`` that is no rigid pose; ``part`` is "position" or "orientation"."""

    def __init__(self, part: str, problem: str) -> None:
        super().__init__(f"pose {part}: {problem}")
        self.part = part


def pose_arrays(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(t (3,) float64 position, R (3, 3) rotation) of a ``geometry_msgs/Pose``.

    The quaternion is normalised first.  Raises :class:`PoseMessageError` for a
    non-finite position or a quaternion that cannot be normalised (zero, or a
    norm or unit quaternion that is not finite, e.g. (1e200, 1e200, 0, 0)).
    """
    p, o = pose.position, pose.orientation
    t = np.array([p.x, p.y, p.z], np.float64)  # (3,)
    if not np.isfinite(t).all():
        raise PoseMessageError("position", f"{t.tolist()} is not finite")
    q = np.array([o.w, o.x, o.y, o.z], np.float64)  # (4,) w, x, y, z
    with np.errstate(over="ignore", invalid="ignore"):
        n = float(np.linalg.norm(q))
        unit = q / n if math.isfinite(n) and n > 1e-9 else np.full(4, np.nan)
    if not np.isfinite(unit).all():
        raise PoseMessageError(
            "orientation", f"quaternion (x, y, z, w) = {[o.x, o.y, o.z, o.w]} cannot be normalised "
            f"(norm {n:g}); send a rotation, e.g. (0, 0, sin(yaw/2), cos(yaw/2))")
    return t, rotations.quaternion_to_matrix(unit)


def add_time(stamp: Time, seconds: float) -> Time:
    """``stamp + seconds`` as a new ``builtin_interfaces/Time``."""
    ns = stamp.sec * _NSEC + stamp.nanosec + int(round(seconds * _NSEC))
    return Time(sec=ns // _NSEC, nanosec=ns % _NSEC)


def record_fields(frames: MotionRecord, stamp: Time) -> BodyFrameFields:
    """The BodyFrame fields of every frame of ``frames``; frame i stamped ``stamp + i / frames.fps``.

    Raises :class:`~demos_ros.core.record.RecordError` (a ``ValueError``) when
    the record has no pose latent, no decoded hand pose or an invalid frame.
    """
    if frames.body_latent is None:
        raise RecordError("MotionRecord.body_latent: BodyFrame carries the pose-prior latent θp; encode "
                          "body_pose with the pose prior first")
    if frames.hand_pose is None:
        raise RecordError("MotionRecord.hand_pose: BodyFrame carries the decoded hand pose; add it with "
                          "demos_ros.core.body.sequence.with_decoded(model, record)")
    invalid = np.flatnonzero(frames.state == AnchorState.INVALID)
    if len(invalid):
        raise RecordError(f"MotionRecord.state: frame {int(invalid[0])} is INVALID (-1); BodyFrame carries "
                          "STATE_IDLE..STATE_LYING only")
    T = len(frames)
    R = frames.root_matrix()                                           # (T, 3, 3)
    q = rotations.matrix_to_quaternion(R)                              # (T, 4) wxyz
    return BodyFrameFields(
        stamp_ns=stamp_ns(stamp) + np.round(np.arange(T) / frames.fps * _NSEC).astype(np.int64),
        frame_index=frames.frame_indices(), betas=frames.betas, t=frames.t, q_xyzw=q[:, [1, 2, 3, 0]],
        r6=rotations.matrix_to_rot6d(R).astype(np.float32),           # (T, 6) orthonormalised
        axis_angle=rotations.matrix_to_axis_angle(R).astype(np.float32),
        latent=frames.body_latent, body_pose=frames.body_pose.reshape(T, BODY_POSE_DIM),
        hand_pca=frames.hand_pca, hand_pose=frames.hand_pose.reshape(T, 2, NUM_HAND_JOINTS * 3),
        joints=None if frames.joints is None else frames.joints.reshape(T, -1),
        state=frames.state, phase=frames.phase, phase_step=frames.omega)


def fields_to_msgs(f: BodyFrameFields, frame_id: str, body_id: str) -> list[BodyFrameMsg]:
    """One ``BodyFrame`` message object per frame of ``f``."""
    msgs = []
    for i in range(len(f.stamp_ns)):
        m = BodyFrameMsg()
        ns = int(f.stamp_ns[i])
        m.header.stamp = Time(sec=ns // _NSEC, nanosec=ns % _NSEC)
        m.header.frame_id = frame_id
        m.body_id = body_id
        m.frame_index = int(f.frame_index[i])
        m.betas = np.asarray(f.betas, np.float32)
        x, y, z, w = f.q_xyzw[i]
        m.root_pose = _pose(f.t[i], (w, x, y, z))
        m.root_orient_6d = f.r6[i]
        m.root_orient_axis_angle = f.axis_angle[i]
        m.body_pose_latent = np.asarray(f.latent[i], np.float32)
        m.body_pose = np.asarray(f.body_pose[i], np.float32)
        m.left_hand_pca, m.right_hand_pca = (np.asarray(a, np.float32) for a in f.hand_pca[i])
        m.left_hand_pose, m.right_hand_pose = (np.asarray(a, np.float32) for a in f.hand_pose[i])
        if f.joints is not None:
            m.joints = np.asarray(f.joints[i], np.float32).tolist()
        m.state = int(f.state[i])
        m.phase = float(f.phase[i])
        m.phase_step = float(f.phase_step[i])
        msgs.append(m)
    return msgs


def frames_to_msgs(
    frames: MotionRecord,
    stamp: Time,
    frame_id: str,
    body_id: str,
) -> list[BodyFrameMsg]:
    """One ``BodyFrame`` message per frame; frame i is stamped ``stamp + i / frames.fps``
    (:func:`record_fields`: the same checks and errors)."""
    return fields_to_msgs(record_fields(frames, stamp), frame_id, body_id)


def msgs_to_frames(msgs: Sequence[BodyFrameMsg], frame_rate: float = FPS) -> MotionRecord:
    """Stack ``BodyFrame`` messages of one body into a :class:`MotionRecord`.

    Root position comes from ``root_pose.position`` and orientation from
    ``root_orient_6d`` (the native representation); ``phase_step`` is ω.
    ``joints`` is kept only when every message carries all 55 joints; the
    record's frame rate is ``frame_rate`` (Hz).  Raises ``ValueError`` (a
    :class:`~demos_ros.core.record.RecordError`) on empty input or bad values.
    """
    if len(msgs) == 0:
        raise ValueError("msgs_to_frames: no BodyFrame messages given")
    T = len(msgs)
    stack = lambda get: np.stack([np.asarray(get(m), np.float32) for m in msgs])  # noqa: E731
    joints = None
    if all(len(m.joints) == NUM_JOINTS * 3 for m in msgs):
        joints = stack(lambda m: m.joints).reshape(T, NUM_JOINTS, 3)
    return MotionRecord(
        t=stack(lambda m: (m.root_pose.position.x, m.root_pose.position.y, m.root_pose.position.z)),
        r6=stack(lambda m: m.root_orient_6d),
        betas=np.asarray(msgs[0].betas, np.float32),
        body_latent=stack(lambda m: m.body_pose_latent),
        body_pose=stack(lambda m: m.body_pose).reshape(T, NUM_BODY_JOINTS, 3),
        hand_pca=stack(lambda m: (m.left_hand_pca, m.right_hand_pca)),
        hand_pose=stack(lambda m: (m.left_hand_pose, m.right_hand_pose)).reshape(T, 2, NUM_HAND_JOINTS, 3),
        state=np.array([m.state for m in msgs]),
        phase=np.array([m.phase for m in msgs], np.float32),
        omega=np.array([m.phase_step for m in msgs], np.float32),
        frame_index=np.array([m.frame_index for m in msgs]),
        joints=joints,
        fps=frame_rate,
    )


def motion_to_msg(motion: Motion, stamp: Time, frame_id: str, body_id: str) -> MotionMsg:
    """A ``Motion`` message; its frames are stamped from ``stamp`` at ``motion.frame_rate``."""
    msg = MotionMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.body_id = body_id
    msg.kind = int(motion.kind)
    msg.frame_rate = float(motion.frame_rate)
    msg.frames = frames_to_msgs(motion.frames, stamp, frame_id, body_id)
    R_goal = rotations.rot6d_to_matrix(motion.goal_r6.astype(np.float64))
    msg.goal = _pose(motion.goal_t, rotations.matrix_to_quaternion(R_goal))
    msg.goal_state = int(motion.goal_state)
    return msg


def motion_to_bytes(motion: Motion, stamp: Time, frame_id: str, body_id: str) -> bytes:
    """:func:`motion_to_msg` serialised (:mod:`demos_ros.ros.cdr`: no message objects; ``Publisher.publish``
    takes the bytes, ``rclpy.serialization.deserialize_message`` reads them back)."""
    q = rotations.matrix_to_quaternion(rotations.rot6d_to_matrix(motion.goal_r6.astype(np.float64)))   # wxyz
    return motion_bytes(stamp, frame_id, body_id, int(motion.kind), float(motion.frame_rate),
                        record_fields(motion.frames, stamp), np.asarray(motion.goal_t, np.float64),
                        q[[1, 2, 3, 0]], int(motion.goal_state))


def msg_to_motion(msg: MotionMsg) -> Motion:
    """The core :class:`Motion` of a ``Motion`` message."""
    goal_t, R_goal = pose_arrays(msg.goal)
    return Motion(
        frames=msgs_to_frames(msg.frames, frame_rate=msg.frame_rate),
        goal_t=goal_t,
        goal_r6=rotations.matrix_to_rot6d(R_goal),
        goal_state=msg.goal_state,
        kind=msg.kind,
    )
