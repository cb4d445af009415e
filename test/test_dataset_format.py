"""Unified sample format: write -> read round trip, stride-5 windows, split by scene."""
import json

import numpy as np
import pytest

from demos_ros.core.dataset import format as fmt
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.synthetic import idle_record, straight_walk_record
from demos_ros.core.dataset.windows import split_scenes, window_starts
from demos_ros.core.dataset.writer import DatasetWriter
from demos_ros.core.record import (
    MotionRecord, RecordError, motion_kind, phase_steps, rest_goal_frames, segment_goal_frames,
)

K = 60
STRIDE = 5


def _with_extras(rec: MotionRecord, rng, invalid=()) -> MotionRecord:
    """Random hand poses / latents and explicit goals so every stored field is non-trivial."""
    T = len(rec)
    state = rec.state.copy()
    state[list(invalid)] = -1
    goal = np.where(np.arange(T) < T // 2, T // 2, T - 1)
    return MotionRecord(t=rec.t, r6=rec.r6, betas=rng.normal(size=10), body_pose=rec.body_pose + 0.01,
                        hand_pca=rng.normal(size=(T, 2, 12)), state=state, phase=rec.phase, omega=rec.omega,
                        kind=rec.kind, goal_frame=goal, body_latent=rng.normal(size=(T, 32)))


def _fake_perception(S: int, rng):
    return {"sap": rng.random((S, 36, 18), dtype=np.float32), "sap_mask": rng.random((S, 36, 18)) > 0.5,
            "bep": rng.random((S, 41, 41), dtype=np.float32), "bep_mask": rng.random((S, 41, 41)) > 0.5}


@pytest.fixture()
def written(tmp_path):
    rng = np.random.default_rng(0)
    cfg = DatasetConfig(shard_frames=200)          # small shards: several per split
    w = DatasetWriter(tmp_path / "ds", cfg, has_latent=True, perception_shape=(36, 18, 41))
    recs = {
        "a": [_with_extras(straight_walk_record((0, 0), (4, 1), speed=1.1), rng, invalid=(70,)),
              _with_extras(idle_record(150, xy=(1, 2), yaw=0.7, kind="idle"), rng)],
        "b": [_with_extras(straight_walk_record((2, 2), (-1, 3), speed=0.9), rng)],
        "c": [_with_extras(idle_record(61), rng), _with_extras(idle_record(40), rng)],   # 1 and 0 windows
    }
    splits = {"a": "train", "b": "test", "c": "train"}
    stored = []
    for name, rs in recs.items():
        cloud = rng.normal(size=(500, 3)).astype(np.float32)
        si = w.add_scene(f"scene_{name}", "room", 1, splits[name], cloud, json.dumps({"n": name}))
        for r in rs:
            per = _fake_perception(len(w.starts_of(r)), rng)
            w.add_motion(si, r, per)
            stored.append((si, r, per))
    w.close()
    return tmp_path / "ds", stored, splits


def test_window_starts_stride_and_validity():
    state = np.zeros(200, np.int8)
    starts = window_starts(state, K, STRIDE)
    assert np.all(starts % STRIDE == 0)
    assert starts[0] == 0 and starts[-1] + K <= 199
    assert len(starts) == (200 - K - 1) // STRIDE + 1
    state[100] = -1                                   # windows that contain frame 100 are dropped
    s2 = window_starts(state, K, STRIDE)
    assert all(not (s <= 100 <= s + K) for s in s2)
    assert set(s2) == {s for s in starts if not (s <= 100 <= s + K)}
    assert len(window_starts(np.zeros(K, np.int8), K, STRIDE)) == 0       # too short for one window
    assert list(window_starts(np.zeros(K + 1, np.int8), K, STRIDE)) == [0]


def test_split_by_scene_is_disjoint_and_deterministic():
    a = split_scenes(40, 0.25, seed=3)
    assert (a == "test").sum() == 10 and (a == "train").sum() == 30
    assert np.array_equal(a, split_scenes(40, 0.25, seed=3))
    assert not np.array_equal(a, split_scenes(40, 0.25, seed=4))
    assert (split_scenes(2, 0.1, 0) == "test").sum() == 1          # at least one test scene
    assert (split_scenes(1, 0.5, 0) == "train").all()               # a single scene stays in train


def test_round_trip_equality_dtypes_shapes(written):
    root, stored, splits = written
    r = DatasetReader(root)
    assert r.has_latent and r.has_perception and r.horizon == K and r.stride == STRIDE
    # every array on disk has its documented dtype and shape
    for k, sh in enumerate(r.shards):
        for spec in fmt.enabled_arrays(fmt.ALL_ARRAYS, {"has_latent": True, "has_perception": True}):
            arr = sh[spec.name]
            assert isinstance(arr, np.memmap), spec.name
            assert arr.dtype == np.dtype(spec.dtype), spec.name
            assert arr.shape[1:] == spec.tail, spec.name
    # every sample equals the record window it was cut from
    seen = 0
    for split in fmt.SPLITS:
        rows = r.split_index(split)
        for i in range(len(rows)):
            s = r.sample(split, i)
            si = int(s["scene"])
            assert r.scenes[si]["split"] == split
            cands = [(rec, per) for (sj, rec, per) in stored if sj == si
                     and np.array_equal(rec.betas, s["betas"])]
            assert len(cands) == 1
            rec, per = cands[0]
            T0 = int(s["start"])
            starts = list(window_starts(rec.state, K, STRIDE))
            j = starts.index(T0)
            w = slice(T0 + 1, T0 + K + 1)
            np.testing.assert_array_equal(s["t0"], rec.t[T0])
            np.testing.assert_array_equal(s["r0"], rec.r6[T0])
            np.testing.assert_array_equal(s["pose0"], rec.body_pose[T0])
            np.testing.assert_array_equal(s["latent0"], rec.body_latent[T0])
            np.testing.assert_array_equal(s["hand0"], rec.hand_pca[T0])
            assert s["state0"] == rec.state[T0] and s["phase0"] == rec.phase[T0]
            np.testing.assert_array_equal(s["route_t"], rec.t[w])
            np.testing.assert_array_equal(s["route_r"], rec.r6[w])
            np.testing.assert_array_equal(s["pose"], rec.body_pose[w])
            np.testing.assert_array_equal(s["latent"], rec.body_latent[w])
            np.testing.assert_array_equal(s["hand"], rec.hand_pca[w])
            np.testing.assert_array_equal(s["state"], rec.state[w])
            np.testing.assert_array_equal(s["phase"], rec.phase[w])
            np.testing.assert_array_equal(s["omega"], rec.omega[w])
            g = rec.goal_frame[T0]
            np.testing.assert_array_equal(s["goal_t"], rec.t[g])
            np.testing.assert_array_equal(s["goal_r"], rec.r6[g])
            assert s["goal_state"] == rec.state[g]
            for key in ("sap", "sap_mask", "bep", "bep_mask"):
                np.testing.assert_array_equal(s[key], per[key][j])
            assert (s["state"] >= 0).all()                    # no invalid frame in any window
            shapes = {"t0": (3,), "r0": (6,), "betas": (10,), "pose0": (21, 3), "latent0": (32,),
                      "hand0": (2, 12), "route_t": (K, 3), "route_r": (K, 6), "pose": (K, 21, 3),
                      "latent": (K, 32), "hand": (K, 2, 12), "state": (K,), "phase": (K,), "omega": (K,)}
            for key, shape in shapes.items():
                assert s[key].shape == shape, key
            assert s["route_t"].dtype == np.float32 and s["state"].dtype == np.int64
            seen += 1
    expected = sum(len(window_starts(rec.state, K, STRIDE)) for _, rec, _ in stored)
    assert seen == expected
    # the walk with an invalid frame at 70 lost exactly the windows containing it
    walk = stored[0][1]
    full = window_starts(np.zeros(len(walk), np.int8), K, STRIDE)
    assert len(window_starts(walk.state, K, STRIDE)) == sum(1 for s in full if not s <= 70 <= s + K)


def test_index_counts_scene_clouds_and_split(written):
    root, stored, splits = written
    r = DatasetReader(root)
    assert len(r.shards) >= 3                             # shard_frames=200 split the train motions
    train_scenes = {s["id"] for s in r.scenes if s["split"] == "train"}
    test_scenes = {s["id"] for s in r.scenes if s["split"] == "test"}
    assert train_scenes == {"scene_a", "scene_c"} and test_scenes == {"scene_b"}
    for split in fmt.SPLITS:
        scenes = {int(r.sample(split, i)["scene"]) for i in range(len(r.split_index(split)))}
        assert {r.scenes[k]["id"] for k in scenes} <= (train_scenes if split == "train" else test_scenes)
        assert r.index["counts"][split]["samples"] == len(r.split_index(split))
    c = r.scene_cloud(0)
    assert c.dtype == np.float32 and c.shape == (500, 3)
    st = r.index["counts"]["train"]["samples_per_state"]
    assert sum(st.values()) == r.index["counts"]["train"]["samples"]


def test_reader_rejects_unfinished_or_foreign_directories(tmp_path, written):
    with pytest.raises(fmt.DatasetFormatError, match="index.json"):
        DatasetReader(tmp_path)
    root, _, _ = written
    index = json.loads((root / "index.json").read_text())
    index["version"] = 99
    (root / "index.json").write_text(json.dumps(index))
    with pytest.raises(fmt.DatasetFormatError, match="version"):
        DatasetReader(root)


def test_truncated_shard_array_is_reported(written):
    root, _, _ = written
    r = DatasetReader(root)
    path = r.shards[0].path / "frame_t.npy"
    arr = np.load(path)
    np.save(path, arr[:-1])
    with pytest.raises(fmt.DatasetFormatError, match="frame_t"):
        DatasetReader(root).sample_at(0, 0)


def test_motion_record_validates_fields():
    rec = idle_record(10)
    with pytest.raises(RecordError, match="body_pose: expected shape"):
        MotionRecord(t=rec.t, r6=rec.r6, betas=rec.betas, body_pose=np.zeros((10, 22, 3)), hand_pca=rec.hand_pca,
                     state=rec.state, phase=rec.phase, omega=rec.omega)
    with pytest.raises(RecordError, match="t: non-finite"):
        MotionRecord(t=rec.t * np.nan, r6=rec.r6, betas=rec.betas, body_pose=rec.body_pose,
                     hand_pca=rec.hand_pca, state=rec.state, phase=rec.phase, omega=rec.omega)
    with pytest.raises(RecordError, match="state: value 7"):
        MotionRecord(t=rec.t, r6=rec.r6, betas=rec.betas, body_pose=rec.body_pose, hand_pca=rec.hand_pca,
                     state=np.full(10, 7), phase=rec.phase, omega=rec.omega)
    with pytest.raises(RecordError, match="goal_frame: values must lie in"):
        MotionRecord(t=rec.t, r6=rec.r6, betas=rec.betas, body_pose=rec.body_pose, hand_pca=rec.hand_pca,
                     state=rec.state, phase=rec.phase, omega=rec.omega, goal_frame=np.full(10, 10))
    with pytest.raises(RecordError, match="kind"):
        MotionRecord(t=rec.t, r6=rec.r6, betas=rec.betas, body_pose=rec.body_pose, hand_pca=rec.hand_pca,
                     state=rec.state, phase=rec.phase, omega=rec.omega, kind="dance")


def test_phase_is_in_zero_one_exclusive():
    """float64 phase mod 1 cast to float32 can round to exactly 1.0; the record wraps it to 0."""
    rec = straight_walk_record((0, 0), (5, 0))
    assert rec.phase.dtype == np.float32
    assert rec.phase.min() >= 0.0 and rec.phase.max() < 1.0
    phase = np.array([0.0, 0.25, 1.0 - 1e-9, 1.0, 1.25, -1e-9], np.float64)
    wrapped = MotionRecord(t=np.zeros((6, 3)), r6=np.tile([1, 0, 0, 0, 1, 0], (6, 1)), betas=np.zeros(10),
                           body_pose=np.zeros((6, 21, 3)), hand_pca=np.zeros((6, 2, 12)), state=np.ones(6),
                           phase=phase, omega=np.zeros(6)).phase
    np.testing.assert_array_equal(wrapped, np.float32([0.0, 0.25, 0.0, 0.0, 0.25, 0.0]))


def test_goal_on_trailing_invalid_frames_falls_back_to_the_last_valid_frame(tmp_path):
    """A motion that ends in invalid frames with no rest after them: goals stay on valid frames."""
    walk = straight_walk_record((0, 0), (4, 0), idle_before=10, idle_after=0)    # ends walking, no rest
    T = len(walk)
    state = walk.state.copy()
    state[-5:] = -1
    rec = MotionRecord(t=walk.t, r6=walk.r6, betas=walk.betas, body_pose=walk.body_pose, hand_pca=walk.hand_pca,
                       state=state, phase=walk.phase, omega=walk.omega, kind="walk")
    goals = rec.goals()
    assert (rec.state[goals] >= 0).all()
    assert goals.max() == T - 6                                  # the last valid frame
    named = MotionRecord(**{**{k: getattr(rec, k) for k in ("t", "r6", "betas", "body_pose", "hand_pca", "state",
                                                           "phase", "omega")}, "goal_frame": np.full(T, T - 1)})
    assert (named.goals() == T - 6).all()
    w = DatasetWriter(tmp_path / "ds", DatasetConfig())
    si = w.add_scene("s", "room", 0, "train", np.zeros((4, 3), np.float32))
    assert w.add_motion(si, rec) > 0
    w.close()
    r = DatasetReader(tmp_path / "ds")
    for i in range(len(r.split_index("train"))):
        s = r.sample("train", i)
        assert s["goal_state"] >= 0
        np.testing.assert_array_equal(s["goal_t"], rec.t[T - 6])


def test_reader_returns_the_stored_motion_as_a_record(written):
    root, stored, _ = written
    r = DatasetReader(root)
    rec = r.motion(0, 0)
    si, src, _ = stored[0]
    assert isinstance(rec, MotionRecord) and r.motion_scene(0, 0) == si and rec.kind == src.kind
    for name in ("t", "r6", "betas", "body_pose", "hand_pca", "state", "phase", "omega", "body_latent"):
        np.testing.assert_array_equal(getattr(rec, name), getattr(src, name), err_msg=name)


def test_record_cut_and_batch():
    from demos_ros.core.record import RecordBatch

    rec = straight_walk_record((0, 0), (3, 0))
    goal = np.full(len(rec), len(rec) - 1)
    rec = MotionRecord(**{**{k: getattr(rec, k) for k in ("t", "r6", "betas", "body_pose", "hand_pca", "state",
                                                         "phase", "omega", "kind")}, "goal_frame": goal})
    part = rec.cut(10, 71)
    assert len(part) == 61 and (part.goal_frame == 60).all()
    np.testing.assert_array_equal(part.t, rec.t[10:71])
    batch = RecordBatch.stack([part, rec.cut(20, 81)])
    assert batch.t.shape == (2, 61, 3) and batch.betas.shape == (2, 10) and batch.state.dtype == np.int8
    np.testing.assert_array_equal(batch[1].phase, rec.phase[20:81])
    with pytest.raises(RecordError, match="differ in length"):
        RecordBatch.stack([part, rec])
    with pytest.raises(RecordError, match="RecordBatch.body_pose: expected shape"):
        RecordBatch(**{**{k: getattr(batch, k) for k in ("t", "r6", "betas", "hand_pca", "state", "phase",
                                                        "omega")}, "body_pose": np.zeros((2, 61, 21))})


def test_writer_refuses_to_overwrite(written):
    root, _, _ = written
    with pytest.raises(FileExistsError):
        DatasetWriter(root)


def test_default_goal_is_the_arrival_at_the_next_rest():
    rec = straight_walk_record((0, 0), (3, 0), speed=1.0, idle_before=20, idle_after=40)
    goals = rest_goal_frames(rec.t, rec.state, 30.0)
    walk = np.flatnonzero(rec.state == 1)
    arrive = goals[0]
    # standing before the walk and walking both aim at the standing spot at the end
    assert np.all(goals[: walk[-1]] == arrive)
    assert walk[-1] - 2 <= arrive <= walk[-1] + 3
    np.testing.assert_allclose(rec.t[arrive, :2], [3.0, 0.0], atol=0.05)
    assert np.all(goals[arrive + 1:] == len(rec) - 1)        # no rest follows the final one
    # the writer uses it when the record names no goal
    assert np.array_equal(rec.goals(), goals)


def test_phase_steps_match_the_phase_rate():
    rec = straight_walk_record((0, 0), (3, 0), speed=1.0)
    omega = phase_steps(rec.phase, rec.state)
    loco = rec.state == 1
    np.testing.assert_allclose(omega[loco], rec.omega[loco], atol=1e-6)   # wraps 0.99 -> 0.02 correctly
    assert np.all(omega[~loco] == 0)


def test_motion_kind_is_the_most_involved_activity():
    assert motion_kind(np.zeros(5, np.int8)) == "idle"
    assert motion_kind(np.array([0, 1, 0], np.int8)) == "walk"
    assert motion_kind(np.array([0, 1, 2], np.int8)) == "sit"
    assert motion_kind(np.array([0, 1, 3], np.int8)) == "lie"
    assert motion_kind(np.zeros(5, np.int8), [("idle", 0, 2), ("sit_down", 2, 3)]) == "sit"


def test_segment_goals_skip_short_pauses():
    segs = [("idle", 0, 40), ("walk", 40, 100), ("sit_down", 140, 60), ("sit_idle", 200, 15),
            ("lie_down", 215, 120), ("lie_idle", 335, 90), ("get_up", 425, 100)]
    T = 525
    g = segment_goal_frames(segs, T)
    assert np.all(g[:335] == 335)            # standing, walking, sitting on the edge: aim at lying
    assert np.all(g[335:] == T - 1)
    assert np.all(segment_goal_frames([("walk", 0, 10)], 10) == 9)
