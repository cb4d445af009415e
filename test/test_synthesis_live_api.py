"""The synthesiser API a live node uses: a cloud prepared apart from the loop (`prepare_scene` /
`use_scene`) and goals for some bodies only."""
import numpy as np
import pytest

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.synthesiser import PreparedScene, SynthesisError, Synthesiser
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud

START = (-1.5, 0.0, 0.0)


@pytest.fixture(scope="module")
def parts():
    nets = tiny_networks()
    return nets, BodyModel.from_config(), furnished_cloud()


def _started(parts):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, SynthesisConfig(), seed=1)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(2.0, -1.0)])
    return s


def test_preparing_a_scene_changes_nothing_until_it_is_used(parts):
    a, b = _started(parts), _started(parts)
    moved = parts[2] + np.array([0.0, 0.0, 0.0], np.float32)
    moved = np.concatenate([moved, np.array([[0.0, 1.0, 0.5]] * 50, np.float32)])   # a new obstacle
    graph_before = a.graph
    prepared = a.prepare_scene(moved)
    assert isinstance(prepared, PreparedScene) and prepared.points == len(moved)
    assert a.graph is graph_before                                                   # untouched
    fa, fb = a.step(), b.step()
    assert np.array_equal(fa.t, fb.t)                                                # same state, same tick
    a.use_scene(prepared)
    b.update_scene(moved)
    assert a.graph is prepared.graph
    fa, fb = a.step(), b.step()
    assert np.allclose(fa.t, fb.t) and np.allclose(fa.latent, fb.latent)            # update_scene = both


def test_a_cloud_without_finite_points_or_a_bad_centre_is_a_clear_error(parts):
    s = _started(parts)
    with pytest.raises(SynthesisError, match="no finite point"):
        s.prepare_scene(np.full((10, 3), np.nan, np.float32))
    with pytest.raises(SynthesisError, match="centre"):
        s.prepare_scene(parts[2], centre=np.array([np.inf, 0.0, 0.0]))
    fresh = Synthesiser(parts[0], parts[1], SynthesisConfig())
    with pytest.raises(SynthesisError, match="reset"):
        fresh.prepare_scene(parts[2])
    prepared = s.prepare_scene(parts[2])
    with pytest.raises(SynthesisError, match="reset"):
        fresh.use_scene(prepared)
    assert fresh.prepare_scene(parts[2], centre=np.array([-1.5, 0.0, 0.9])).points == len(parts[2])


def test_a_goal_for_one_body_leaves_the_others_goals(parts):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, SynthesisConfig(), seed=1)
    s.reset(np.asarray([START, (-0.8, 2.4, 0.5)]), cloud)
    assert s.set_goal([(2.0, -1.0), (0.0, 2.0)]) == ["", ""]
    before = s.step().goal_t
    assert s.set_goal([(2.2, -1.2)], bodies=[0]) == [""]
    after = s.step()
    assert np.allclose(after.goal_t[1], before[1]) and not np.allclose(after.goal_t[0], before[0])
    with pytest.raises(SynthesisError, match="outside"):
        s.set_goal([(0.0, 0.0)], bodies=[2])
    with pytest.raises(SynthesisError, match="1 goals for 2 bodies"):
        s.set_goal([(0.0, 0.0)], bodies=[0, 1])
