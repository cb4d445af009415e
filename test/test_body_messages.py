"""BodyFrame / Motion messages: CDR round trips and conversion to core arrays."""
import dataclasses

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from demos_ros.core import rotations
from demos_ros.core.constants import AnchorState
from demos_ros.core.record import Motion, MotionKind, MotionRecord, RecordError
from demos_ros.msg import BodyFrame, Motion as MotionMsg
from demos_ros.ros.body_msgs import add_time, frames_to_msgs, motion_to_msg, msg_to_motion, msgs_to_frames


def random_frames(T: int, seed: int = 0, with_joints: bool = True) -> MotionRecord:
    rng = np.random.default_rng(seed)
    R = rotations.axis_angle_to_matrix(rng.normal(size=(T, 3)))
    return MotionRecord(
        t=rng.normal(size=(T, 3)),
        r6=rotations.matrix_to_rot6d(R),
        betas=rng.normal(size=10),
        body_latent=rng.normal(size=(T, 32)),
        body_pose=rng.normal(scale=0.3, size=(T, 21, 3)),
        hand_pca=rng.normal(size=(T, 2, 12)),
        hand_pose=rng.normal(scale=0.2, size=(T, 2, 15, 3)),
        state=rng.integers(0, 4, size=T),
        phase=rng.uniform(0, 1, size=T),
        omega=rng.uniform(0, 0.05, size=T),
        frame_index=np.arange(100, 100 + T),
        joints=rng.normal(size=(T, 55, 3)) if with_joints else None,
    )


def assert_frames_equal(a: MotionRecord, b: MotionRecord, atol=1e-6):
    for name in ("t", "r6", "betas", "body_latent", "body_pose", "hand_pca", "hand_pose", "phase", "omega"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=atol, err_msg=name)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.frame_indices(), b.frame_indices())
    assert a.fps == b.fps
    if a.joints is None:
        assert b.joints is None
    else:
        np.testing.assert_allclose(a.joints, b.joints, atol=atol)


def test_state_constants_match_core_enum():
    for state in AnchorState:
        if state != AnchorState.INVALID:          # a message never carries an invalid frame
            assert getattr(BodyFrame, f"STATE_{state.name}") == state.value
    for kind in MotionKind:
        assert getattr(MotionMsg, f"KIND_{kind.name}") == kind.value


def test_body_frame_cdr_round_trip_field_by_field():
    frames = random_frames(3)
    stamp = Time(sec=1700000000, nanosec=999_000_000)
    msgs = frames_to_msgs(frames, stamp, "map", "demos_0")
    back = [deserialize_message(serialize_message(m), BodyFrame) for m in msgs]
    for m, b in zip(msgs, back):
        assert b.header.frame_id == "map" and b.body_id == "demos_0"
        assert (b.header.stamp.sec, b.header.stamp.nanosec) == (m.header.stamp.sec, m.header.stamp.nanosec)
        for name in ("betas", "root_orient_6d", "root_orient_axis_angle", "body_pose_latent", "body_pose",
                     "left_hand_pca", "right_hand_pca", "left_hand_pose", "right_hand_pose", "joints"):
            np.testing.assert_array_equal(np.asarray(getattr(b, name)), np.asarray(getattr(m, name)), err_msg=name)
        assert b.root_pose == m.root_pose
        assert (b.state, b.frame_index) == (m.state, m.frame_index)
        assert b.phase == m.phase and b.phase_step == m.phase_step
    # stamps advance by 1/30 s and carry into seconds correctly
    assert (back[1].header.stamp.sec, back[1].header.stamp.nanosec) == (1700000001, 32_333_333)
    assert_frames_equal(frames, msgs_to_frames(back), atol=1e-6)


def test_root_orientation_representations_agree():
    frames = random_frames(5, seed=3)
    for m in frames_to_msgs(frames, Time(), "map", "b"):
        R6 = rotations.rot6d_to_matrix(np.asarray(m.root_orient_6d, np.float64))
        Raa = rotations.axis_angle_to_matrix(np.asarray(m.root_orient_axis_angle, np.float64))
        o = m.root_pose.orientation
        Rq = rotations.quaternion_to_matrix(np.array([o.w, o.x, o.y, o.z]))
        np.testing.assert_allclose(R6, Raa, atol=1e-5)
        np.testing.assert_allclose(R6, Rq, atol=1e-6)


def test_motion_cdr_round_trip():
    frames = random_frames(60, seed=1, with_joints=False)
    goal_r6 = rotations.matrix_to_rot6d(rotations.matrix_from_yaw(np.array(0.7)))
    motion = Motion(frames, goal_t=np.array([2.0, -1.0, 0.95]), goal_r6=goal_r6,
                    goal_state=AnchorState.SITTING, kind=MotionKind.HYPOTHESIS)
    msg = motion_to_msg(motion, Time(sec=5), "map", "demos_0")
    assert len(msg.frames) == 60 and msg.kind == MotionMsg.KIND_HYPOTHESIS
    back = msg_to_motion(deserialize_message(serialize_message(msg), MotionMsg))
    assert_frames_equal(frames, back.frames)
    np.testing.assert_allclose(back.goal_t, motion.goal_t, atol=1e-9)
    np.testing.assert_allclose(back.goal_r6, goal_r6, atol=1e-6)
    assert back.goal_state == AnchorState.SITTING and back.frame_rate == 30.0
    last = msg.frames[-1].header.stamp
    assert add_time(Time(sec=5), 59 / 30.0) == last


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("t", np.full((2, 3), np.nan), "t: non-finite"),
        ("betas", np.zeros(9), "betas: expected shape (10,)"),
        ("state", np.array([0, 7]), "state: value 7"),
        ("r6", np.zeros((2, 6)), "r6: a 6-D rotation column has zero length"),
    ],
)
def test_bad_frames_are_rejected_with_the_field_named(field, value, message):
    good = random_frames(2)
    kw = {f: getattr(good, f) for f in good.__dataclass_fields__}
    kw[field] = value
    with pytest.raises(RecordError, match=message.replace("(", r"\(").replace(")", r"\)")):
        MotionRecord(**kw)


def test_nan_goal_is_rejected():
    with pytest.raises(RecordError, match="goal_t"):
        Motion(random_frames(1), goal_t=np.array([np.nan, 0, 0]), goal_r6=np.array([1, 0, 0, 0, 1, 0]))


def test_invalid_goal_state_is_rejected():
    with pytest.raises(RecordError, match="goal_state"):
        Motion(random_frames(1), goal_t=np.zeros(3), goal_r6=np.array([1, 0, 0, 0, 1, 0]),
               goal_state=AnchorState.INVALID)


def test_records_the_message_cannot_carry_are_rejected():
    frames = random_frames(3)
    state = frames.state.copy()
    state[1] = AnchorState.INVALID
    with pytest.raises(RecordError, match="state: frame 1 is INVALID"):
        frames_to_msgs(dataclasses.replace(frames, state=state), Time(), "map", "b")
    with pytest.raises(RecordError, match="hand_pose"):
        frames_to_msgs(dataclasses.replace(frames, hand_pose=None), Time(), "map", "b")
    with pytest.raises(RecordError, match="body_latent"):
        frames_to_msgs(dataclasses.replace(frames, body_latent=None), Time(), "map", "b")


def test_record_frame_rate_sets_the_stamps_and_the_motion_rate():
    frames = dataclasses.replace(random_frames(3), fps=10.0)
    msgs = frames_to_msgs(frames, Time(sec=1), "map", "b")
    assert (msgs[2].header.stamp.sec, msgs[2].header.stamp.nanosec) == (1, 200_000_000)
    motion = Motion(frames, goal_t=np.zeros(3), goal_r6=np.array([1, 0, 0, 0, 1, 0]))
    msg = motion_to_msg(motion, Time(), "map", "b")
    assert msg.frame_rate == 10.0 and msg_to_motion(msg).frames.fps == 10.0


def test_a_stored_motion_with_its_body_pass_round_trips_through_messages():
    """Dataset record -> decoded hands and joints (body model) -> BodyFrame messages -> the same record."""
    from demos_ros.core.body.model import BodyModel
    from demos_ros.core.body.sequence import with_decoded
    from demos_ros.core.dataset.synthetic import straight_walk_record

    model = BodyModel.from_config()
    walk = straight_walk_record((0, 0), (1, 0)).cut(10, 14)
    rng = np.random.default_rng(4)
    rec = dataclasses.replace(walk, body_latent=rng.normal(size=(4, 32)), hand_pca=rng.normal(size=(4, 2, 12)))
    full = with_decoded(model, rec, joints=True)
    assert full.hand_pose.shape == (4, 2, 15, 3) and np.abs(full.hand_pose).max() > 0
    np.testing.assert_allclose(full.joints[:, 0], rec.t, atol=1e-5)        # t is the pelvis joint
    back = msgs_to_frames([deserialize_message(serialize_message(m), BodyFrame)
                           for m in frames_to_msgs(full, Time(), "map", "b")])
    assert_frames_equal(full, back)
    assert (back.state == rec.state).all() and back.state.dtype == np.int8
