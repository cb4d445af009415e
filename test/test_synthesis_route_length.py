"""The route length limit: RouteNet's route slowed to ``loop.max_speed`` and kept from running past
a floor goal (``loop.route_to_goal``) before PoseNet reads it."""
import numpy as np
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import FPS
from demos_ros.core.synthesis.config import LoopConfig, SynthesisConfig
from demos_ros.core.synthesis.route_length import limit_route_length, route_length_limits
from demos_ros.core.synthesis.synthesiser import GoalStatus
from demos_ros.core.synthesis.traced_networks import TracedTick
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud
from test_synthesis_synthesiser import START, UNGROUNDED, _run
from test_synthesis_traced_networks import _inputs


def _walk(speed, K=60, sway=0.03):
    """(1, K, 3) a walk along x at ``speed`` m/s with a lateral sway and a pelvis bob."""
    i = torch.arange(1, K + 1, dtype=torch.float64)
    return torch.stack([speed * i / FPS, sway * torch.sin(i / 5), 0.02 * torch.sin(i / 3)], -1)[None]


def _length(t):
    xy = t[..., :2]
    return torch.diff(xy, dim=1, prepend=torch.zeros_like(xy[:, :1])).norm(dim=-1).sum(1)


def test_a_long_route_is_shortened_to_the_limit_keeping_its_shape_and_height():
    t = torch.cat([_walk(1.8), _walk(0.6)])                                    # (2, K, 3): 3.6 m and 1.2 m
    out = limit_route_length(t, torch.tensor([2.0, 2.0]))
    assert _length(out)[0].item() == pytest.approx(2.0, rel=1e-9)             # limited
    torch.testing.assert_close(out[1], t[1])                                   # a shorter route is untouched
    torch.testing.assert_close(out[..., 2], t[..., 2])                         # the pelvis height too
    ratio = out[0, :, :2] / t[0, :, :2]
    torch.testing.assert_close(ratio, torch.full_like(ratio, ratio[0, 0].item()))   # the same path, scaled


def test_no_limit_an_infinite_one_and_a_standing_route_pass_unchanged():
    t = _walk(1.8)
    assert limit_route_length(t, None) is t
    torch.testing.assert_close(limit_route_length(t, torch.tensor([float("inf")])), t)
    still = torch.zeros(1, 60, 3, dtype=torch.float64)
    torch.testing.assert_close(limit_route_length(still, torch.tensor([1.0])), still)


def test_the_limits_come_from_the_speed_and_the_goals():
    body = np.zeros((4, 2))
    goal = np.array([[5.0, 0.0], [0.5, 0.0], [0.2, 0.0], [0.5, 0.0]])
    walking = np.array([True, True, False, False])
    reached = np.array([False, False, True, False])
    lim = route_length_limits(4, 60, 1.0, body, goal, walking, reached, 0.3)
    np.testing.assert_allclose(lim, [2.0, 0.8, 0.2, 2.0])                     # speed; goal + ε; goal; speed
    lim = route_length_limits(4, 60, None, body, goal, walking, reached, 0.3)
    np.testing.assert_allclose(lim, [5.3, 0.8, 0.2, np.inf])


def test_the_tick_networks_apply_the_limit_before_posenet():
    nets = tiny_networks()
    x = _inputs(nets, 2)
    tick = TracedTick(nets.route, nets.pose)
    lim = torch.tensor([0.05, float("inf")])
    with torch.no_grad():
        t0, _, out0 = tick.eager(x, torch.Generator().manual_seed(0))
        t1, _, out1 = tick.eager(x, torch.Generator().manual_seed(0), lim)
    torch.testing.assert_close(t1, limit_route_length(t0, lim))
    assert _length(t1)[0] <= 0.05 + 1e-6 and torch.equal(t1[1], t0[1])
    assert not torch.allclose(out0.omega[0], out1.omega[0])                    # PoseNet read the shorter route
    t2, _, out2 = tick(x, torch.Generator().manual_seed(0), lim)               # the traced graph does the same
    torch.testing.assert_close(t2, t1, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(out2.pose, out1.pose, rtol=1e-5, atol=1e-5)


def test_a_body_that_reached_its_goal_is_never_routed_past_it(monkeypatch):
    seen = []
    from demos_ros.core.synthesis import traced_networks as tn
    real = tn.limit_route_length
    monkeypatch.setattr(tn, "limit_route_length", lambda t, m: seen.append(m.clone()) or real(t, m))
    cfg = SynthesisConfig(loop=LoopConfig(max_speed=1.2, route_to_goal=True, hypothesis_every=1, net_fast_path=False,
                                          goal_tolerance=5.0), grounding=UNGROUNDED.grounding)
    parts = (tiny_networks(), BodyModel.from_config(), furnished_cloud())
    s, reasons, frames = _run(parts, starts=(START,), goal=(-0.5, 0.0), ticks=3, cfg=cfg)
    assert reasons == [""] and frames[0].goal_status[0] == GoalStatus.REACHED      # within 5 m at once
    d = np.linalg.norm(frames[0].t[0, :2] - np.array([-0.5, 0.0]))
    assert seen[1].item() == pytest.approx(d, abs=1e-6)                       # after reaching: the distance itself
    assert seen[0].item() <= 1.2 * 2.0 + 1e-9


def test_the_limits_are_validated():
    with pytest.raises(ValueError, match="max_speed"):
        LoopConfig(max_speed=-1.0)
    with pytest.raises(ValueError, match="max_speed"):
        LoopConfig(max_speed=float("nan"))
    assert LoopConfig(max_speed=None).max_speed is None
