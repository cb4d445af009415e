"""The synthesis node's edge modules, in-process: static frames, cloud ingestion, tick statistics,
start poses, body messages and paths, the decimated mesh."""
from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.skinning import farthest_point_subset
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisError, SynthesisFrame, prepare_scene
from demos_ros.msg import BodyFrame
from demos_ros.ros.body_markers import BONES, decimate_by_clustering
from demos_ros.ros.body_msgs import msgs_to_frames
from demos_ros.ros.cloud_ingest import CloudIngest
from demos_ros.ros.frames import FrameError, FrameMap, parse_transform
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.realtime import RealtimeError, policy_text, use_fifo
from demos_ros.ros.scene_process import ScenePreparer
from demos_ros.ros.synthesis_diagnostics import TickStats
from demos_ros.ros.synthesis_msgs import body_frame_msgs, path_msg, phase_step
from demos_ros.ros.synthesis_settings import DESCRIPTIONS, SynthesisSettings, start_poses

CAMERA = [0.0, 0.0, 1.2, -0.5, 0.5, -0.5, 0.5]


def test_the_optical_camera_example_maps_its_axes_onto_the_world():
    tf = parse_transform("camera_optical", CAMERA)
    np.testing.assert_allclose(tf.R @ [0, 0, 1], [1, 0, 0], atol=1e-12)      # optical z (forward) = world x
    np.testing.assert_allclose(tf.R @ [0, 1, 0], [0, 0, -1], atol=1e-12)     # optical y (down) = world -z
    np.testing.assert_allclose(tf.apply(np.array([[0.0, 0.0, 2.0]])), [[2.0, 0.0, 1.2]], atol=1e-6)
    t, R = tf.apply_pose(np.zeros(3), np.eye(3))
    np.testing.assert_allclose(t, [0, 0, 1.2]) and np.testing.assert_allclose(R, tf.R)
    scaled = parse_transform("c", [0, 0, 0, 0, 0, 0, 5.0])                    # normalised
    np.testing.assert_allclose(scaled.R, np.eye(3))


@pytest.mark.parametrize("values, match", [([0.0] * 6, "7 numbers"), ([0, 0, np.nan, 0, 0, 0, 1], "NaN"),
                                           ([0.0] * 7, "zero")])
def test_a_bad_transform_is_a_clear_error(values, match):
    with pytest.raises(FrameError, match=match):
        parse_transform("cam", values)


def test_the_frame_map_passes_world_clouds_and_names_unknown_frames():
    fm = FrameMap("map", {"cam": parse_transform("cam", [1, 2, 3, 0, 0, 0, 1])})
    pts = np.ones((4, 3), np.float32)
    assert fm.points_to_world("map", pts) is pts and fm.points_to_world("", pts) is pts
    assert fm.to_world("/map") is None
    np.testing.assert_allclose(fm.points_to_world("cam", pts), pts + [1, 2, 3])
    with pytest.raises(FrameError, match=r"frame 'lidar'.*known: map, cam.*transform.lidar"):
        fm.to_world("lidar")


def test_start_poses_line_bodies_up_to_the_left_or_take_one_triple_each():
    a = start_poses([1.0, 2.0, math.pi / 2], 3, 0.5)
    np.testing.assert_allclose(a, [(1.0, 2.0, math.pi / 2), (0.5, 2.0, math.pi / 2), (0.0, 2.0, math.pi / 2)],
                               atol=1e-12)
    assert start_poses([0, 0, 0, 1, 1, 1], 2, 9.0) == [(0, 0, 0), (1, 1, 1)]


def test_tick_stats_count_missed_ticks_and_the_achieved_rate():
    s = TickStats(30.0)
    t = [k / 30 for k in range(30)] + [29 / 30 + 4 / 30]                      # one period of 4 ticks
    for x in t:
        s.add(x, 0.005)
    assert s.missed == 3 and s.ticks == 31
    assert 25 < s.achieved_hz() < 30.5
    assert s.tick_ms()["p50"] == pytest.approx(5.0)
    s.add(0.5, 0.001)                                                          # the clock went back
    assert s.achieved_hz() == 0.0 and s.missed == 3 and s.tick_ms()["max"] == pytest.approx(1.0)


def _msg(points, frame="map"):
    return create_cloud(Header(frame_id=frame), points)


def test_cloud_ingestion_keeps_only_the_latest_and_reports_bad_clouds():
    gate, seen, reports = threading.Event(), [], []

    def prepare(xyz, centre):
        seen.append(len(xyz))
        if len(seen) == 1:
            gate.wait(10)                                 # the worker is busy with the first cloud
        return SimpleNamespace(points=len(xyz))

    fm = FrameMap("map", {"cam": parse_transform("cam", [0, 0, 1, 0, 0, 0, 1])})
    ing = CloudIngest(prepare, fm, max_points=1000, report=lambda cause, text: reports.append((cause, text)))
    try:
        ing.submit(_msg(np.zeros((10, 3))), 0.0, np.zeros(3))
        deadline = time.monotonic() + 5
        while not seen and time.monotonic() < deadline:
            time.sleep(0.01)
        for n in (20, 30, 40):                            # arrive while the worker is busy: only 40 is kept
            ing.submit(_msg(np.zeros((n, 3)), "cam"), 1.0, np.zeros(3))
        gate.set()
        deadline = time.monotonic() + 5
        while ing.prepared < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        got = ing.take()
        assert seen == [10, 40] and ing.superseded == 2 and ing.received == 4
        assert got.received_points == 40 and got.frame_id == "cam"
        np.testing.assert_allclose(got.points[:, 2], 1.0)            # moved by the cam transform
        assert ing.take() is None                                   # taken once

        def one(msg):                                               # submit and wait until it is handled
            done = ing.prepared + ing.rejected
            ing.submit(msg, 2.0, np.zeros(3))
            deadline = time.monotonic() + 5
            while ing.prepared + ing.rejected == done and time.monotonic() < deadline:
                time.sleep(0.01)

        bad = _msg(np.zeros((5, 3)))
        bad.data = bad.data[:-3]                                    # truncated
        one(bad)
        one(_msg(np.zeros((5, 3)), "lidar"))                        # unknown frame
        one(_msg(np.full((5, 3), np.nan)))                          # no finite point
        assert ing.rejected == 3 and ing.take() is None             # nothing replaced the last good cloud
        one(_msg(np.random.default_rng(0).normal(size=(5000, 3))))
        got = ing.take()
        assert got.received_points == 5000 and len(got.points) == 1000          # thinned by a stride of 5
        causes = {c[1] if len(c) > 1 else c for c, _ in reports}
        assert {"layout", "frame", "empty", "thinned"} <= causes, reports
        assert any("data" in text and "truncated" in text for _, text in reports)
    finally:
        ing.close()


def _frame(B=2):
    rng = np.random.default_rng(0)
    t = rng.normal(size=(B, 3))
    return SynthesisFrame(tick=7, stamp=0.0, t=t, r6=np.tile([1.0, 0, 0, 0, 1, 0], (B, 1)),
                          latent=rng.normal(size=(B, 32)), hand=rng.normal(size=(B, 24)) * 0.1,
                          body_pose=rng.normal(size=(B, 21, 3)) * 0.1, betas=np.zeros((B, 10)),
                          joints=t[:, None] + rng.normal(size=(B, 55, 3)) * 0.3, state=np.array([1, 0][:B]),
                          phase=np.array([0.1, 0.0][:B]), goal_t=np.full((B, 3), np.nan),
                          goal_status=[GoalStatus.NONE] * B, plan_t=t[:, None] + np.zeros((B, 60, 3)))


def test_body_frames_carry_each_body_and_read_back():
    f = _frame()
    bm = BodyModel.from_config()
    omega = phase_step(f.phase, np.array([0.95, 0.3]), f.state)
    np.testing.assert_allclose(omega, [0.15, 0.0], atol=1e-6)                 # wraps round; 0 outside walking
    msgs = [deserialize_message(raw, BodyFrame) for raw in body_frame_msgs(f, bm, omega, Time(sec=3), "map",
                                                                          ["a", "b"])]
    assert [m.body_id for m in msgs] == ["a", "b"] and all(m.frame_index == 7 for m in msgs)
    rec = msgs_to_frames(msgs[:1])
    np.testing.assert_allclose(rec.t[0], f.t[0], atol=1e-6)
    np.testing.assert_allclose(rec.joints[0], f.joints[0], atol=1e-5)
    assert int(rec.state[0]) == AnchorState.LOCOMOTION and rec.omega[0] == pytest.approx(0.15, abs=1e-6)


def test_a_path_faces_along_the_route_and_is_stamped_per_frame():
    route = np.stack([np.zeros(5), np.arange(5.0), np.full(5, 0.9)], 1)       # along +y
    p = deserialize_message(path_msg(Header(frame_id="map", stamp=Time(sec=1)), route), PathMsg)
    assert len(p.poses) == 5 and p.poses[0].header.frame_id == "map"
    yaw = 2 * math.atan2(p.poses[2].pose.orientation.z, p.poses[2].pose.orientation.w)
    assert yaw == pytest.approx(math.pi / 2)
    assert p.poses[3].header.stamp.nanosec == pytest.approx(1e8, abs=1)        # 3 / 30 s later


def test_the_decimated_mesh_indexes_its_cluster_vertices_without_degenerate_triangles():
    bm = BodyModel.from_config()
    rest, _ = bm.rest_template()
    keep = farthest_point_subset(bm, 300)
    faces = decimate_by_clustering(rest, bm.faces, keep)
    assert 200 < len(faces) < len(bm.faces) and faces.max() < len(keep)
    assert (faces[:, 0] != faces[:, 1]).all() and (faces[:, 1] != faces[:, 2]).all()
    assert len(np.unique(np.sort(faces, 1), axis=0)) == len(faces)
    assert BONES.shape == (54, 2)


def test_the_shipped_parameter_file_holds_every_parameter_at_its_default():
    path = Path(__file__).resolve().parents[1] / "config" / "ros" / "synthesis_node.yaml"
    params = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    defaults = {f.name: getattr(SynthesisSettings(), f.name) for f in dataclasses.fields(SynthesisSettings)}
    assert set(params) == set(defaults) == set(DESCRIPTIONS)
    for name, value in defaults.items():
        assert (list(value) if isinstance(value, tuple) else value) == params[name], name


def test_a_child_process_prepares_the_same_scene_and_sends_back_its_errors():
    cloud = np.concatenate([np.random.default_rng(0).uniform(-2, 2, (4000, 3)) * [1, 1, 0],
                            [[0.5, 0.5, 0.6]] * 100]).astype(np.float32)
    centre, cfg = np.array([0.0, 0.0, 0.9]), SynthesisConfig()
    prep = ScenePreparer(cfg, nice=1)
    try:
        got = prep(cloud, centre)
        want = prepare_scene(cloud, centre, cfg)
        assert got.points == want.points and np.array_equal(got.graph.cls, want.graph.cls)
        with pytest.raises(SynthesisError, match="no finite point"):
            prep(np.full((5, 3), np.nan, np.float32), centre)
        assert prep(cloud, centre).points == want.points          # still serving after an error
    finally:
        prep.close()


def test_garbage_collector_passes_are_timed_until_closed():
    import gc

    from demos_ros.ros.synthesis_diagnostics import GcPauses
    pauses = GcPauses()
    try:
        junk = [[i] for i in range(100_000)]                 # something for a full pass to walk
        gc.collect()
        v = pauses.values()
        assert int(v["gc_collections"]) >= 1 and float(v["gc_pause_ms_max"]) > 0.0
        assert float(v["gc_pause_ms_total"]) >= float(v["gc_pause_ms_max"])
        del junk
    finally:
        pauses.close()
    n = pauses.collections
    gc.collect()
    assert pauses.collections == n                            # closed: no longer called


def _in_a_thread(fn):
    """``fn()``'s result or exception, run in a thread of its own (its scheduling dies with it)."""
    out = {}

    def run():
        try:
            out["value"] = fn()
        except Exception as exc:  # noqa: BLE001 - handed back to the test
            out["error"] = exc
    t = threading.Thread(target=run)
    t.start()
    t.join()
    return out


def test_realtime_priority_sets_the_calling_thread_only_or_says_how_to_allow_it(monkeypatch):
    def fifo():
        use_fifo(7)
        return policy_text()
    before = policy_text()
    out = _in_a_thread(fifo)
    if "value" in out:                                       # allowed here (root, CAP_SYS_NICE or an rtprio limit)
        assert out["value"] == "SCHED_FIFO 7"

        def child_policy():
            use_fifo(7)
            return subprocess.run([sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"],
                                  capture_output=True, text=True, check=True).stdout.strip()
        assert _in_a_thread(child_policy)["value"] == str(os.SCHED_OTHER)   # what it starts runs normally
    else:
        assert isinstance(out["error"], RealtimeError) and "rtprio" in str(out["error"])
    assert policy_text() == before                           # the other threads keep their policy
    use_fifo(0)                                              # 0: nothing changes
    assert policy_text() == before
    assert isinstance(_in_a_thread(lambda: use_fifo(1000)).get("error"), RealtimeError)

    def refuse(*_):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    err = _in_a_thread(lambda: use_fifo(50))["error"]
    assert isinstance(err, RealtimeError)
    assert "SCHED_FIFO priority 50 (Operation not permitted)" in str(err) and "CAP_SYS_NICE" in str(err)
