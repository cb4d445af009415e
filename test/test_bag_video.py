"""bag_video renders the synthesised body from a recorded bag and summarises the run.

The bag is written here with rosbags, as the recorder of ``make demo`` writes
it: a scene cloud with a moving blob, 30 Hz BodyFrames (one late tick),
diagnostics whose goal status turns to "reached", and a markers topic.
"""
from __future__ import annotations

import json

import imageio_ffmpeg
import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from demos_ros.core.render.draw import View
from demos_ros.ros import bag_video
from demos_ros.ros.bag_types import project_typestore
from demos_ros.ros.body_msgs import add_time, frames_to_msgs
from demos_ros.ros.pointcloud2 import create_cloud
from test_body_messages import random_frames

NS = "/demo"
T0 = 50 * 1_000_000_000
PERIOD = 33_333_333
N_BODY = 12
LATE = 6                      # body frame 6 comes one tick late: a missed tick


def floor_and_blob(k: int) -> np.ndarray:
    g = np.arange(-3.0, 3.0, 0.1) + 0.05                                           # cell centres
    x, y = np.meshgrid(g, g)
    floor = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)            # (3600, 3)
    blob = np.random.default_rng(k).normal([-2.0 + 0.5 * k, 1.0, 1.0], 0.1, size=(200, 3))  # a moving person
    return np.concatenate([floor, blob])


def diagnostics(goal: str, stamp: Time, tick_p99: float = 9.5) -> DiagnosticArray:
    status = DiagnosticStatus(name="synthesis_node: demos_0", message="ok",
                              values=[KeyValue(key="goal status", value=goal), KeyValue(key="state", value="walk")])
    node = DiagnosticStatus(name="synthesis_node: synthesis", message="ok",
                            values=[KeyValue(key="rate_hz_achieved", value="29.98"),
                                    KeyValue(key="tick_ms_p99", value=f"{tick_p99:.1f}"),
                                    KeyValue(key="cloud_frame", value="map")])
    return DiagnosticArray(header=Header(stamp=stamp), status=[status, node])


def write_demo_bag(path, storage=StoragePlugin.MCAP, body_xy=None) -> list:
    """``body_xy``: put the pelvis at (x, y, 0.9) on every frame (default: random_frames' places)."""
    store = project_typestore()
    rec = random_frames(N_BODY, seed=6)
    if body_xy is not None:
        rec.t[:] = [body_xy[0], body_xy[1], 0.9]
    msgs = frames_to_msgs(rec, Time(sec=50), "map", "demos_0")
    for m in msgs[LATE:]:
        m.header.stamp = add_time(m.header.stamp, PERIOD * 1e-9)  # the late tick shifts the rest
    with Writer(path, version=9, storage_plugin=storage) as w:
        c_cloud = w.add_connection(f"{NS}/cloud", "sensor_msgs/msg/PointCloud2", typestore=store)
        c_body = w.add_connection(f"{NS}/body", "demos_ros/msg/BodyFrame", typestore=store)
        c_diag = w.add_connection(f"{NS}/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", typestore=store)
        c_markers = w.add_connection(f"{NS}/markers", "visualization_msgs/msg/MarkerArray", typestore=store)
        records = []
        for k in range(4):                                            # 4 clouds at 10 Hz
            records.append((T0 + k * 100_000_000, c_cloud, create_cloud("map", floor_and_blob(k))))
        for i, m in enumerate(msgs):
            received = T0 + i * PERIOD + (PERIOD if i >= LATE else 0) + 2_000_000   # 2 ms transport delay
            records.append((received, c_body, m))
            records.append((received, c_markers, MarkerArray()))
        for i, goal in enumerate(["active", "active", "reached", "reached", "active", "reached"]):
            records.append((T0 + i * 66_666_666, c_diag, diagnostics(goal, Time(sec=50), 9.5 + i)))
        for stamp, conn, msg in sorted(records, key=lambda r: r[0]):
            w.write(conn, stamp, serialize_message(msg))
    return msgs


def test_summary_reports_rates_missed_ticks_and_goal_events(tmp_path):
    write_demo_bag(tmp_path / "bag")
    summary = bag_video.summarise(bag_video.read_bag(tmp_path / "bag"))
    body = summary["bodies"]["demos_0"]
    assert body["frames"] == N_BODY and body["missed_ticks"] == 1
    # 12 frames over 12 periods (one of them doubled)
    assert body["rate_hz"] == pytest.approx((N_BODY - 1) / (N_BODY * PERIOD * 1e-9), rel=1e-6)
    assert body["rate_hz_received"] == pytest.approx(body["rate_hz"], rel=1e-6)
    assert body["max_period_ms"] == pytest.approx(2 * PERIOD * 1e-6, abs=1e-3)
    assert body["p99_period_ms"] > PERIOD * 1e-6
    assert [round(g["t"], 3) for g in summary["goal_reached"]] == [round((2 * 66_666_666 - 2_000_000) * 1e-9, 3),
                                                                    round((5 * 66_666_666 - 2_000_000) * 1e-9, 3)]
    assert summary["goal_reached"][0]["key"] == "goal status"
    assert summary["clouds"] == 4
    assert summary["node"]["tick_ms_p99"] == pytest.approx(14.5) and summary["node"]["rate_hz_achieved"] == 29.98
    assert "cloud_frame" not in summary["node"]                       # numbers only
    assert summary["topics"][f"{NS}/markers"] == N_BODY and summary["topics"][f"{NS}/body"] == N_BODY


def test_period_stats_of_a_steady_stream():
    t = np.arange(31) * PERIOD
    stats = bag_video.period_stats(t)
    assert stats["rate_hz"] == pytest.approx(30.0, rel=1e-6) and stats["missed_ticks"] == 0
    assert bag_video.period_stats(t[:1])["rate_hz"] is None


def test_cli_writes_a_video_of_the_body_and_the_summary(tmp_path, capsys):
    write_demo_bag(tmp_path / "bag", StoragePlugin.SQLITE3)
    code = bag_video.main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--every", "3",
                           "--width", "320", "--height", "240"])
    assert code == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["video"]["frames"] == 4 and summary["bodies"]["demos_0"]["frames"] == N_BODY
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "out" / "body.mp4"))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(240, 320, 3) for f in reader]
    assert meta["size"] == (320, 240) and len(frames) == 4
    assert all(f.std() > 10 for f in frames)                          # pictures, not blank frames
    assert "goal reached: 2 time(s)" in capsys.readouterr().out


def test_moving_points_are_split_from_the_static_scene():
    keys_static = bag_video.voxel_keys(floor_and_blob(0)[:3600], bag_video.STATIC_VOXEL)
    keys_blob = bag_video.voxel_keys(floor_and_blob(3)[3600:], bag_video.STATIC_VOXEL)
    assert not np.isin(keys_blob, keys_static).any()
    assert len(np.unique(keys_static)) == 3600                         # one point per 10 cm cell


def test_a_bag_without_bodies_is_a_clear_error(tmp_path):
    store = project_typestore()
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/cloud", "sensor_msgs/msg/PointCloud2", typestore=store)
        w.write(c, T0, serialize_message(create_cloud("map", floor_and_blob(0))))
    with pytest.raises(bag_video.BagContentError, match="no demos_ros/msg/BodyFrame topic"):
        bag_video.read_bag(tmp_path / "bag")
    contents = bag_video.BagContents({}, None, np.zeros(0, np.int64), [], {})
    with pytest.raises(bag_video.BagContentError, match="no body 'x'"):
        bag_video.render_video(tmp_path / "bag", contents, tmp_path / "v.mp4", None,
                               bag_video.VideoOptions(body_id="x", view=View()))


def test_collisions_with_the_moving_points_are_counted(tmp_path):
    from demos_ros.core.body.model import BodyModel
    model = BodyModel.build()
    write_demo_bag(tmp_path / "hit", body_xy=(-1.5, 1.0))             # where the blob passes (x -2 .. -0.5, y 1)
    write_demo_bag(tmp_path / "miss", body_xy=(2.0, -2.0))            # far from it, on the static floor
    hit = bag_video.moving_collisions(tmp_path / "hit", bag_video.read_bag(tmp_path / "hit"), model, every=1)
    miss = bag_video.moving_collisions(tmp_path / "miss", bag_video.read_bag(tmp_path / "miss"), model, every=1)
    assert hit["collided"] and hit["collision_frames"] > 0 and hit["frames_checked"] == N_BODY
    assert hit["first_collision_s"] is not None
    assert not miss["collided"] and miss["collision_frames"] == 0 and miss["first_collision_s"] is None
