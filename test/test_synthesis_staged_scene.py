"""A new cloud prepared on the tick thread a slice per tick (`loop.scene_ticks`): the same scene as the
one-shot preparation, swapped in complete, the previous scene in use until then, the newest cloud winning."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.config import LoopConfig, SynthesisConfig
from demos_ros.core.synthesis.stages import StageRunner, drain
from demos_ros.core.synthesis.synthesiser import (PREPARE_STAGES, SynthesisError, Synthesiser, prepare_scene,
                                                  prepare_scene_stages)
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud

START = (-1.5, 0.0, 0.0)
STAGED = dataclasses.replace(SynthesisConfig(), loop=LoopConfig(scene_ticks=3))
GRAPH_ARRAYS = ("origin", "height", "count", "coverage", "cls", "blocked", "blocked_box", "clearance", "walkable",
                "edges", "component", "region", "region_centroid", "region_axis", "region_extent")


@pytest.fixture(scope="module")
def parts():
    nets = tiny_networks()
    return nets, BodyModel.from_config(), furnished_cloud()


def _started(parts, cfg=STAGED, seed=1):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, cfg, seed=seed)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(2.0, -1.0)])
    s.step()
    return s


def _with_obstacle(cloud, x):
    """The cloud and a 0.3 m block of points at (x, 1.0): a person who walked in."""
    g = np.stack(np.meshgrid(np.arange(0.0, 0.3, 0.02), np.arange(0.0, 0.3, 0.02), np.arange(0.0, 1.6, 0.05)), -1)
    return np.concatenate([cloud, (g.reshape(-1, 3) + (x, 1.0, 0.0)).astype(np.float32)])   # (N + M, 3)


def _same_scene(scene, graph, want) -> bool:
    """Whether the scene and graph in use equal ``want`` (a PreparedScene) exactly, every array."""
    for name in GRAPH_ARRAYS:
        if not np.array_equal(getattr(graph, name), getattr(want.graph, name), equal_nan=True):
            return False
    if (graph.shape, graph.z_floor) != (want.graph.shape, want.graph.z_floor):
        return False
    for cloud, ref in ((scene.perception, want.scene.perception), (scene.crop, want.scene.crop)):
        if not all(np.array_equal(getattr(cloud, a), getattr(ref, a)) for a in ("x", "y", "z")):
            return False
        if tuple(cloud.index[:5]) != tuple(ref.index[:5]) or not np.array_equal(cloud.index.start, ref.index.start):
            return False
    return True


def test_a_staged_cloud_is_the_one_shot_scene_swapped_in_at_the_third_tick(parts):
    s = _started(parts)
    before_scene, before_graph = s._scene, s.graph
    moved = _with_obstacle(parts[2], -0.5)
    centre = s._current().t[0].copy()                      # the graph is built around body 0 as it is now
    s.update_scene(moved, 0.1)
    assert s.preparing and s.graph is before_graph
    spent = []
    for _ in range(2):                                     # two ticks on the previous scene, a slice each
        f = s.step()
        spent.append(f.timings["scene"])
        assert s.graph is before_graph and s._scene is before_scene and s.preparing
    f = s.step()                                           # the third tick: complete, swapped in, used
    spent.append(f.timings["scene"])
    assert not s.preparing and s.graph is not before_graph
    assert _same_scene(s._scene, s.graph, prepare_scene(moved, centre, s.cfg))
    assert all(t > 0 for t in spent) and s.step().timings["scene"] == 0.0
    assert not _same_scene(before_scene, before_graph, prepare_scene(moved, centre, s.cfg))   # it did change


def test_a_newer_cloud_supersedes_the_one_in_preparation_by_its_deadline(parts):
    s = _started(parts)
    before = s.graph
    first, second = _with_obstacle(parts[2], -0.5), _with_obstacle(parts[2], 1.6)
    s.update_scene(first)
    s.step()
    centre = s._current().t[0].copy()
    s.update_scene(second)                                 # latest wins: the first is dropped
    s.step()
    assert s.graph is before and s.preparing               # the previous scene until the second is complete
    s.step()                                               # the first one's third tick: the second is in use
    assert not s.preparing and _same_scene(s._scene, s.graph, prepare_scene(second, centre, s.cfg))
    clouds = [_with_obstacle(parts[2], x) for x in (-0.5, 1.6, -0.2, 1.3)]
    for k, cloud in enumerate(clouds):                     # a cloud every tick: still a scene every third tick
        centre = s._current().t[0].copy()
        s.update_scene(cloud)
        s.step()
        assert s.preparing == (k != 2)
        if k == 2:
            assert _same_scene(s._scene, s.graph, prepare_scene(cloud, centre, s.cfg))


def test_the_staged_loop_is_deterministic_for_a_seed_and_use_scene_wins_over_a_preparation(parts):
    runs = []
    for _ in range(2):
        s = _started(parts, seed=3)
        frames = []
        for k in range(7):
            if k % 3 == 0:
                s.update_scene(_with_obstacle(parts[2], -0.5 + 0.1 * k))
            frames.append(s.step())
        runs.append(frames)
    for a, b in zip(*runs):
        assert np.array_equal(a.t, b.t) and np.array_equal(a.joints, b.joints) and a.events == b.events
    s = _started(parts)
    s.update_scene(_with_obstacle(parts[2], -0.5))
    given = s.prepare_scene(parts[2])
    s.use_scene(given)                                     # a scene handed in is newer than the one in preparation
    assert not s.preparing and s.graph is given.graph
    for _ in range(3):
        s.step()
    assert s.graph is given.graph


def test_a_bad_cloud_is_refused_at_update_scene_and_a_failing_one_keeps_the_previous_scene(parts):
    s = _started(parts)
    with pytest.raises(SynthesisError, match="no finite point"):
        s.update_scene(np.full((10, 3), np.nan, np.float32))
    with pytest.raises(SynthesisError, match="cloud"):
        s.update_scene(np.zeros((0, 3)))
    assert not s.preparing
    before = s.graph
    far = np.concatenate([parts[2], np.array([[2.0e5, 0.0, 0.0]], np.float32)])   # beyond perception.max_coordinate
    s.update_scene(far)
    events = sum((s.step().events for _ in range(3)), [])
    assert not s.preparing and s.graph is before
    assert any("dropped" in e and "previous scene" in e for e in events)
    with pytest.raises(ValueError, match="scene_ticks"):
        LoopConfig(scene_ticks=0)


def test_stage_runner_spreads_the_stages_evenly_and_ends_at_the_last_tick():
    def job(log):
        for k in range(PREPARE_STAGES - 1):
            log.append(k)
            yield
        log.append("end")
        return "result"

    log = []
    runner = StageRunner(job(log), PREPARE_STAGES, ticks=3)
    seen = []
    for _ in range(3):
        done, result = runner.advance()
        seen.append(len(log))
    assert (done, result) == (True, "result") and seen == [-(-k * PREPARE_STAGES // 3) for k in (1, 2, 3)]
    log = []
    runner = StageRunner(job(log), PREPARE_STAGES - 2, ticks=2)          # fewer stages announced: still ends at 2
    assert runner.advance() == (False, None) and runner.advance() == (True, "result")
    assert drain(job([])) == "result"
    stages = prepare_scene_stages(furnished_cloud()[::3], np.array([-1.5, 0.0, 0.9]), SynthesisConfig())
    assert sum(1 for _ in stages) == PREPARE_STAGES        # its yields: the checks' + PREPARE_STAGES - 1 between stages


def test_stage_runner_spreads_the_stages_by_share_and_ends_at_the_last_tick_with_one():
    def job(log):
        for k in range(8):                                  # 9 stages
            log.append(k)
            yield
        log.append("end")
        return "result"

    for shares, want in (((1, 0, 1), [5, 5, 9]), ((1, 1, 0), [5, 9]), ((0, 1, 1), [0, 5, 9]), ((), [3, 6, 9]),
                         ((0.5, 0, 1), [3, 3, 9]), ((1, 0.5, 0), [6, 9]), ((0, 0, 0), [3, 6, 9])):
        log, seen = [], []
        runner = StageRunner(job(log), 9, ticks=3, shares=shares)
        while True:
            done, result = runner.advance()
            seen.append(len(log))
            if done:
                break
        assert result == "result" and seen == want, (shares, seen)


def test_a_hypothesis_tick_carries_no_slice_of_a_staged_cloud(parts):
    """With loop.scene_around_hypotheses the tick that hypothesises (every 3rd here) runs no stage
    and the tick before it half a share; the other ticks of the cloud's window take the rest and
    the scene in use is the one-shot one."""
    cfg = dataclasses.replace(SynthesisConfig(), loop=LoopConfig(scene_ticks=3, hypothesis_every=3,
                                                                 scene_around_hypotheses=True))
    s = _started(parts, cfg)                                # tick 0 hypothesised
    moved = _with_obstacle(parts[2], -0.5)
    checked = set()
    for lead in range(3):                                   # the hypothesis at the 1st, 2nd or 3rd tick of the window
        while s._hypothesis_ticks(3) != {3 - lead}:
            s.step()
        centre = s._current().t[0].copy()
        s.update_scene(moved if lead % 2 == 0 else parts[2], 0.1)
        want = prepare_scene(moved if lead % 2 == 0 else parts[2], centre, s.cfg)
        for k in range(1, 4):
            runner = s._preparing
            before = runner.done
            f = s.step()
            hyp = f.timings["networks"] > 0
            assert hyp == (k == 3 - lead)
            assert (runner.done == before) == hyp or not s.preparing     # no stage on the hypothesis tick
            if not s.preparing:
                assert not hyp and k == (2 if lead == 0 else 3)
                break
        assert not s.preparing and _same_scene(s._scene, s.graph, want)
        checked.add(lead)
    assert checked == {0, 1, 2}
