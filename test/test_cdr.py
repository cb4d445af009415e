"""The node's serialised markers and paths decode, with rclpy's own decoder, to the messages they stand for."""
from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header
from visualization_msgs.msg import Marker, MarkerArray

from demos_ros.core.synthesis.synthesiser import GoalStatus
from demos_ros.ros.body_markers import BONES, body_markers
from demos_ros.ros.cdr import ENCAPSULATION, marker_array, path_bytes, write_marker
from demos_ros.ros.synthesis_msgs import path_msg


def _as_sent(msg):
    """``msg`` as a subscriber receives it (float32 fields rounded, like the bytes written here)."""
    return deserialize_message(serialize_message(msg), type(msg))


def _marker(stamp, frame_id, ns, i, kind, action, position, orientation, scale, rgba, points, text) -> Marker:
    m = Marker(ns=ns, id=i, type=kind, action=action, text=text)
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.pose.position.x, m.pose.position.y, m.pose.position.z = position
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = orientation
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color.r, m.color.g, m.color.b, m.color.a = rgba
    m.points = [Point(x=x, y=y, z=z) for x, y, z in points.tolist()]
    return m


@pytest.mark.parametrize("n_points", [0, 1, 7])
@pytest.mark.parametrize("ns", ["", "a", "abc", "skeleton"])          # every string length mod 4 (alignment)
def test_markers_decode_to_the_markers_built_from_objects(ns, n_points):
    rng = np.random.default_rng(n_points)
    stamp = Time(sec=1_700_000_000, nanosec=123_456_789)
    specs = [("map", ns, 4, Marker.LINE_LIST, Marker.ADD, tuple(rng.normal(size=3)), (0.0, 0.0, 0.6, 0.8),
              (0.02, 0.5, 3.0), (1.0, 0.6, 0.1, 0.9), rng.normal(size=(n_points, 3)), "x" * n_points),
             ("odom_frame", "goal", -3, Marker.SPHERE, Marker.DELETE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
              (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), np.zeros((0, 3)), "")]
    w = marker_array(len(specs))
    for fr, *rest in specs:
        write_marker(w, stamp, fr, *rest[:4], position=rest[4], orientation=rest[5], scale=rest[6], color=rest[7],
                     points=rest[8], text=rest[9])
    raw = w.bytes()
    expected = _as_sent(MarkerArray(markers=[_marker(stamp, *s) for s in specs]))
    assert raw[:4] == ENCAPSULATION
    assert deserialize_message(raw, MarkerArray) == expected
    assert len(raw) == len(serialize_message(expected))               # no byte more or less than rclpy writes


@pytest.mark.parametrize("K", [0, 1, 60])
@pytest.mark.parametrize("frame_id", ["m", "map", "odom", "world_01"])
def test_a_path_decodes_to_the_path_built_from_objects(K, frame_id):
    rng = np.random.default_rng(K)
    t, q = rng.normal(size=(K, 3)), rng.normal(size=(K, 4))
    stamps = [Time(sec=5 + k // 7, nanosec=k * 1000) for k in range(K)]
    raw = path_bytes(Time(sec=5, nanosec=9), frame_id, t, q, [s.sec * 10**9 + s.nanosec for s in stamps])
    expected = Path(header=Header(stamp=Time(sec=5, nanosec=9), frame_id=frame_id))
    for k in range(K):
        ps = PoseStamped(header=Header(stamp=stamps[k], frame_id=frame_id))
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = t[k].tolist()
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = q[k].tolist()
        expected.poses.append(ps)
    assert deserialize_message(raw, Path) == expected
    assert len(raw) == len(serialize_message(expected))


def test_a_path_message_faces_along_the_route():
    route = np.stack([np.arange(4.0), np.zeros(4), np.full(4, 0.9)], 1)   # along +x
    p = deserialize_message(path_msg(Header(frame_id="map", stamp=Time(sec=2)), route), Path)
    assert [ps.pose.orientation.w for ps in p.poses] == [1.0] * 4
    assert [ps.pose.position.x for ps in p.poses] == [0.0, 1.0, 2.0, 3.0]


class _Frame:
    """The fields of a SynthesisFrame that body_markers reads, for two bodies."""

    def __init__(self) -> None:
        rng = np.random.default_rng(0)
        self.joints = rng.normal(size=(2, 55, 3)) + [0.0, 0.0, 1.0]
        self.goal_t = np.array([[1.0, 2.0, 0.9], [np.nan, np.nan, np.nan]])
        self.goal_status = [GoalStatus.ACTIVE, GoalStatus.NONE]
        self.state = np.array([1, 0])
        self.t = np.array([[0.5, 0.5, 0.9], [2.0, 0.0, 0.9]])


def test_body_markers_hold_each_bodys_skeleton_goal_state_and_asked_for_mesh():
    f, mesh, faces = _Frame(), np.random.default_rng(1).normal(size=(2, 10, 3)), np.array([[0, 1, 2], [2, 3, 9]])
    arr = deserialize_message(body_markers(Header(frame_id="map", stamp=Time(sec=3)), f, ["a", "b"], mesh, faces,
                                           mesh_bodies=(1,)), MarkerArray)
    got = {(m.ns, m.id): m for m in arr.markers}
    assert sorted(got) == [("goal", 0), ("goal", 1), ("mesh", 1), ("skeleton", 0), ("skeleton", 1),
                           ("state", 0), ("state", 1)]
    skel = np.array([(p.x, p.y, p.z) for p in got["skeleton", 1].points])
    np.testing.assert_array_equal(skel, f.joints[1][BONES.reshape(-1)])             # each joint to its parent
    assert got["goal", 0].action == Marker.ADD and got["goal", 0].pose.position.y == 2.0
    assert got["goal", 1].action == Marker.DELETE                                    # no goal: deleted
    assert got["state", 0].text.startswith("a: ") and got["state", 0].pose.position.z > f.joints[0, :, 2].max()
    tri = np.array([(p.x, p.y, p.z) for p in got["mesh", 1].points])
    np.testing.assert_array_equal(tri, mesh[1][faces.reshape(-1)])
    assert all(m.header.frame_id == "map" and m.header.stamp.sec == 3 for m in arr.markers)


def _record(T: int, joints: bool):
    from demos_ros.core.record import MotionRecord
    rng = np.random.default_rng(T)
    r6 = np.tile([1.0, 0.0, 0.0, 0.0, 1.0, 0.0], (T, 1)) + rng.normal(size=(T, 6)) * 0.1
    return MotionRecord(t=rng.normal(size=(T, 3)).astype(np.float32), r6=r6.astype(np.float32),
                        betas=rng.normal(size=10).astype(np.float32),
                        body_pose=rng.normal(size=(T, 21, 3)).astype(np.float32) * 0.2,
                        hand_pca=rng.normal(size=(T, 2, 12)).astype(np.float32),
                        hand_pose=rng.normal(size=(T, 2, 15, 3)).astype(np.float32),
                        body_latent=rng.normal(size=(T, 32)).astype(np.float32),
                        state=rng.integers(0, 4, T), phase=rng.random(T).astype(np.float32),
                        omega=rng.random(T).astype(np.float32), fps=30.0,
                        joints=rng.normal(size=(T, 55, 3)).astype(np.float32) if joints else None,
                        frame_index=np.arange(100, 100 + T))


@pytest.mark.parametrize("body_id", ["b", "demos_0", "demos_12"])
@pytest.mark.parametrize("T,joints", [(1, True), (3, True), (60, True), (2, False)])
def test_a_motion_and_its_body_frames_decode_to_the_messages_built_from_objects(body_id, T, joints):
    from demos_ros.core.record import Motion, MotionKind
    from demos_ros.msg import BodyFrame
    from demos_ros.msg import Motion as MotionMsg
    from demos_ros.ros.body_msgs import fields_to_msgs, motion_to_bytes, motion_to_msg, record_fields
    from demos_ros.ros.cdr import body_frame_bytes

    rec, stamp = _record(T, joints), Time(sec=1_700_000_000, nanosec=999_999_000)   # frames cross a second
    motion = Motion(frames=rec, goal_t=np.array([1.0, 2.0, 0.9]), goal_r6=np.array([1.0, 0, 0, 0, 1, 0]),
                    goal_state=2, kind=MotionKind.LATENT)
    raw = motion_to_bytes(motion, stamp, "map", body_id)
    expected = _as_sent(motion_to_msg(motion, stamp, "map", body_id))
    assert deserialize_message(raw, MotionMsg) == expected
    assert len(raw) == len(serialize_message(expected))
    fields = record_fields(rec, stamp)
    one = deserialize_message(body_frame_bytes(type(fields)(**{k: (v if k == "betas" or v is None else v[-1:])
                                                              for k, v in vars(fields).items()}), "map", body_id),
                              BodyFrame)
    assert one == _as_sent(fields_to_msgs(fields, "map", body_id)[-1])
