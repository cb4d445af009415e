"""rosbag2 files with PointCloud2 and demos_ros messages, written and read by rosbags.

The demos_ros types are registered in rosbags from the .msg text in msg/ (as a
user without our build would do) and their RIHS01 type hashes must equal the
ones rosidl generated at build time; messages serialized by rclpy are decoded
by rosbags and vice versa, field by field.
"""
import json
import os
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from std_msgs.msg import Header

from demos_ros.core import rotations
from demos_ros.core.constants import AnchorState
from demos_ros.core.record import Motion, MotionKind
from demos_ros.msg import BodyFrame, Motion as MotionMsg
from demos_ros.ros.body_msgs import frames_to_msgs, motion_to_msg, msg_to_motion, msgs_to_frames
from demos_ros.ros.pointcloud2 import create_cloud, read_points
from test_body_messages import assert_frames_equal, random_frames

REPO = Path(__file__).resolve().parents[1]
TYPES = ("demos_ros/msg/BodyFrame", "demos_ros/msg/Motion")


@pytest.fixture(scope="module")
def typestore():
    store = get_typestore(Stores.ROS2_KILTED)
    for name in TYPES:
        text = (REPO / "msg" / f"{name.rsplit('/', 1)[1]}.msg").read_text()
        store.register(get_types_from_msg(text, name))
    return store


def rosidl_hash(type_name: str) -> str:
    """The type hash rosidl wrote into share/demos_ros/msg/<Type>.json at build time."""
    share = Path(os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)[0]) / "share" / "demos_ros" / "msg"
    doc = json.loads((share / f"{type_name.rsplit('/', 1)[1]}.json").read_text())
    return next(h["hash_string"] for h in doc["type_hashes"] if h["type_name"] == type_name)


@pytest.mark.parametrize("type_name", TYPES)
def test_type_hash_from_msg_text_equals_rosidl(typestore, type_name):
    assert typestore.hash_rihs01(type_name) == rosidl_hash(type_name)


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_bag_round_trip_cloud_and_body_messages(tmp_path, typestore, storage):
    rng = np.random.default_rng(5)
    xyz = rng.uniform(-3, 3, size=(500, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, size=(500, 3), dtype=np.uint8)
    cloud = create_cloud(Header(stamp=Time(sec=10), frame_id="map"), xyz, rgb)
    frames = random_frames(4, seed=9)
    body_msgs = frames_to_msgs(frames, Time(sec=10), "map", "demos_0")
    goal_r6 = rotations.matrix_to_rot6d(rotations.matrix_from_yaw(np.array(-1.2)))
    motion = Motion(random_frames(60, seed=2, with_joints=False), goal_t=np.array([1.0, 2.0, 0.9]),
                    goal_r6=goal_r6, goal_state=AnchorState.LYING, kind=MotionKind.LATENT)
    motion_msg = motion_to_msg(motion, Time(sec=10), "map", "demos_0")

    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=storage) as writer:
        c_cloud = writer.add_connection("/scene/cloud", "sensor_msgs/msg/PointCloud2", typestore=typestore)
        c_body = writer.add_connection("/demos/body", "demos_ros/msg/BodyFrame", typestore=typestore)
        c_motion = writer.add_connection("/demos/motion", "demos_ros/msg/Motion", typestore=typestore)
        writer.write(c_cloud, 10_000_000_000, serialize_message(cloud))
        for i, m in enumerate(body_msgs):
            writer.write(c_body, 10_000_000_000 + i * 33_333_333, serialize_message(m))
        # one message serialized by rosbags itself (independent encoder)
        native = typestore.deserialize_cdr(serialize_message(motion_msg), "demos_ros/msg/Motion")
        writer.write(c_motion, 10_000_000_000, bytes(typestore.serialize_cdr(native, "demos_ros/msg/Motion")))

    got = {"/scene/cloud": [], "/demos/body": [], "/demos/motion": []}
    with Reader(bag) as reader:
        digests = {conn.msgtype: conn.digest for conn in reader.connections}
        # the bag records the RIHS01 hash of each type; ours must be rosidl's
        for name in TYPES:
            assert digests[name] == rosidl_hash(name)
        for conn, stamp, raw in reader.messages():
            got[conn.topic].append((conn.msgtype, stamp, raw))

    # PointCloud2: rosbags decodes, our reader reads the decoded object
    (mt, stamp, raw), = got["/scene/cloud"]
    decoded = typestore.deserialize_cdr(raw, mt)
    points = read_points(decoded, fields=("rgb",))
    np.testing.assert_array_equal(points.xyz(), xyz)
    assert decoded.header.frame_id == "map" and stamp == 10_000_000_000

    # BodyFrame: rosbags-decoded fields equal what we published; rclpy reads the raw bytes too
    assert [s for _, s, _ in got["/demos/body"]] == [10_000_000_000 + i * 33_333_333 for i in range(4)]
    for (mt, _, raw), sent in zip(got["/demos/body"], body_msgs):
        d = typestore.deserialize_cdr(raw, mt)
        assert d.body_id == "demos_0" and d.header.frame_id == "map" and d.frame_index == sent.frame_index
        np.testing.assert_array_equal(d.betas, sent.betas)
        np.testing.assert_array_equal(d.body_pose, sent.body_pose)
        np.testing.assert_array_equal(d.body_pose_latent, sent.body_pose_latent)
        np.testing.assert_array_equal(d.left_hand_pca, sent.left_hand_pca)
        np.testing.assert_array_equal(d.root_orient_6d, sent.root_orient_6d)
        np.testing.assert_array_equal(d.joints, np.asarray(sent.joints, np.float32))
        assert d.root_pose.orientation.w == sent.root_pose.orientation.w
        assert (d.state, d.phase) == (sent.state, sent.phase)
    assert_frames_equal(frames, msgs_to_frames([deserialize_message(r, BodyFrame) for _, _, r in got["/demos/body"]]))

    # Motion written by rosbags' encoder, read back by rclpy
    (mt, _, raw), = got["/demos/motion"]
    back = msg_to_motion(deserialize_message(raw, MotionMsg))
    assert_frames_equal(motion.frames, back.frames)
    np.testing.assert_allclose(back.goal_t, motion.goal_t)
    assert back.goal_state == AnchorState.LYING and len(typestore.deserialize_cdr(raw, mt).frames) == 60
