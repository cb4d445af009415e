"""The traced tick (`synthesis.loop.net_fast_path`) gives the eager networks' hypothesis and the same motion."""
import dataclasses

import numpy as np
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.config import LoopConfig, SynthesisConfig
from demos_ros.core.synthesis.synthesiser import Synthesiser
from demos_ros.core.synthesis.tick_inputs import BodyState, TickScene, tick_inputs
from demos_ros.core.synthesis.traced_networks import TracedTick
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud


@pytest.fixture(scope="module")
def nets():
    return tiny_networks()


def _inputs(nets, B, seed=0):
    rng = np.random.default_rng(seed)
    scene = TickScene.from_points(furnished_cloud())
    yaw = rng.uniform(-np.pi, np.pi, B)
    r6 = np.stack([np.cos(yaw), np.sin(yaw), 0 * yaw, -np.sin(yaw), np.cos(yaw), 0 * yaw], 1)
    bodies = BodyState(t=np.column_stack([rng.uniform(-2, -1, B), rng.uniform(-1, 1, B), np.full(B, 0.9)]), r6=r6,
                       betas=np.zeros((B, 10)), latent=rng.normal(size=(B, 32)), hand=np.zeros((B, 24)),
                       phase=rng.uniform(0, 1, B))
    goal = np.column_stack([np.full(B, 2.0), np.full(B, -1.0), np.full(B, 0.9)])
    return tick_inputs(scene, bodies, goal, r6, num_points=nets.num_points)[0]


def _outputs(t, r, out):
    return (t, r, out.pose, out.state_logits, out.state_prob, out.omega, out.phase)


@pytest.mark.parametrize("B", [1, 3])
def test_the_traced_tick_gives_the_eager_hypothesis_and_draws_the_same_z(nets, B):
    tick = TracedTick(nets.route, nets.pose)
    for seed in (0, 1):                                    # traced on the first inputs, run on the second too
        x = _inputs(nets, B, seed)
        g1, g2 = torch.Generator().manual_seed(seed), torch.Generator().manual_seed(seed)
        with torch.no_grad():
            want = _outputs(*tick.eager(x, g1))
        got = _outputs(*tick(x, g2))
        for a, b in zip(got, want):
            torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-5)
        assert torch.equal(g1.get_state(), g2.get_state())  # z^p drawn alike: the next draws match too


def test_padded_points_run_the_eager_networks(nets):
    tick = TracedTick(nets.route, nets.pose)
    x = _inputs(nets, 2)
    tick(x, torch.Generator().manual_seed(0))              # a graph for all-real points
    mask = x.points_mask.clone()
    mask[1, -5:] = False                                   # fewer scene points than the crop holds
    x = dataclasses.replace(x, points_mask=mask)
    with torch.no_grad():
        want = _outputs(*tick.eager(x, torch.Generator().manual_seed(0)))
    got = _outputs(*tick(x, torch.Generator().manual_seed(0)))
    for a, b in zip(got, want):
        assert torch.equal(a, b)


def test_the_fast_path_synthesises_the_eager_motion(nets):
    body, cloud = BodyModel.from_config(), furnished_cloud()
    runs = []
    for fast in (True, False):
        cfg = dataclasses.replace(SynthesisConfig(), loop=LoopConfig(net_fast_path=fast))
        s = Synthesiser(nets, body, cfg, method="demos", seed=3)
        s.reset(np.array([(-1.5, 0.0, 0.0), (-1.5, 1.0, 0.0)]), cloud)
        s.set_goal([(2.0, -1.0), (2.0, 1.5)])
        runs.append([s.step() for _ in range(6)])
    for a, b in zip(*runs):
        np.testing.assert_allclose(a.joints, b.joints, atol=1e-4)
        np.testing.assert_allclose(a.plan_t, b.plan_t, atol=1e-4)
        np.testing.assert_array_equal(a.state, b.state)
