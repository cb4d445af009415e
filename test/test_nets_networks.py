"""GoalNet, RouteNet and PoseNet: shapes, probabilities and phases, seeded determinism, and a few
optimisation steps on a tiny batch reduce each loss."""
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.prior import VPoser
from demos_ros.core.constants import NUM_STATES
from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.hypothesis import hypothesise
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.nets.losses import PoseLoss, goal_loss, route_loss
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet
from nets_samples import K, synthetic_batch, tiny_config

torch.set_num_threads(1)


def _nets(cfg):
    torch.manual_seed(0)
    return GoalNet.build(cfg), RouteNet.build(cfg), PoseNet.build(cfg)


def test_shipped_config_builds_the_paper_sizes():
    cfg = NetsConfig.from_config()
    assert cfg.loss.lambdas == (0.3, 0.7, 10.0, 10.0, 1.0, 1.0, 1.0)
    goal, route, pose = _nets(cfg)
    x, _ = network_inputs(synthetic_batch(B=2))
    with torch.no_grad():
        g = goal(x)
        assert g.t.shape == (2, 3) and g.r.shape == (2, 6) and g.mu.shape == (2, 32)
        cond = route.encode(x)
        assert cond.f_s.shape == (2, 128 + 256 + 128) and cond.f_g.shape == (2, 256) and cond.f_sp.shape == (2, 56)
        t, r = route.decode(cond)
        assert t.shape == (2, K, 3) and r.shape == (2, K, 6)
        p = pose(x, cond)
        assert p.pose.shape == (2, K, 56) and p.mu.shape == (2, 64) and p.state_prob.shape == (2, K, NUM_STATES)
    # the Backbone scene feature through an override of one key
    backbone = NetsConfig.from_config(scene={"use_sap": False, "use_bep": False})
    assert backbone.scene.num_points == cfg.scene.num_points
    assert RouteNet.build(backbone).condition_dim == (128, 256)


def test_states_sum_to_one_and_phase_stays_in_unit_interval():
    _, route, pose = _nets(tiny_config())
    b = synthetic_batch(B=3)
    b["phase0"] = torch.tensor([0.0, 0.5, 0.999])
    x, _ = network_inputs(b)
    with torch.no_grad():
        h = hypothesise(route, pose, x, torch.Generator().manual_seed(0))
    p = h.pose
    torch.testing.assert_close(p.state_prob.sum(-1), torch.ones(3, K))
    assert (p.phase >= 0).all() and (p.phase < 1).all()
    assert (p.omega >= 0).all() and (p.omega < pose.omega_max).all()
    # the phase advances by the predicted steps (mod 1)
    step = torch.remainder(p.phase[:, 1:] - p.phase[:, :-1], 1.0)
    torch.testing.assert_close(step, p.omega[:, 1:], atol=1e-5, rtol=0)


def test_sampling_is_deterministic_for_a_seed():
    goal, route, pose = _nets(tiny_config())
    x, _ = network_inputs(synthetic_batch(B=2))
    with torch.no_grad():
        a = goal.sample(x, torch.Generator().manual_seed(7))
        b = goal.sample(x, torch.Generator().manual_seed(7))
        c = goal.sample(x, torch.Generator().manual_seed(8))
        ha = hypothesise(route, pose, x, torch.Generator().manual_seed(7))
        hb = hypothesise(route, pose, x, torch.Generator().manual_seed(7))
        hc = hypothesise(route, pose, x, torch.Generator().manual_seed(8))
    assert torch.equal(a.t, b.t) and torch.equal(a.r, b.r) and not torch.equal(a.t, c.t)
    assert torch.equal(ha.pose.pose, hb.pose.pose) and not torch.equal(ha.pose.pose, hc.pose.pose)
    assert torch.equal(ha.route_t, hc.route_t)                  # the route is deterministic


def _steps(params, loss_fn, n=25, lr=3e-3):
    opt = torch.optim.Adam(params, lr=lr)
    losses = []
    for _ in range(n):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return losses


@pytest.fixture(scope="module")
def pose_loss():
    torch.manual_seed(0)
    return PoseLoss.build(BodyModel.build(), VPoser().eval(), tiny_config().loss)


def test_a_few_steps_reduce_each_loss(pose_loss):
    goal, route, pose = _nets(tiny_config())
    x, _ = network_inputs(synthetic_batch(B=4))
    g = torch.Generator().manual_seed(0)
    lg = _steps(goal.parameters(), lambda: goal_loss(goal(x, g), x)[0])
    lr = _steps(route.parameters(), lambda: route_loss(*route(x), x)[0])
    cond = route.encode(x).detach()
    lp = _steps(pose.parameters(), lambda: pose_loss(pose(x, cond, g), x)[0], n=15)
    for name, losses in (("goal", lg), ("route", lr), ("pose", lp)):
        assert losses[-1] < 0.7 * losses[0], (name, losses)


def test_pose_loss_terms_each_fall(pose_loss):
    """Every supervised term of L_pose goes down, not only their sum."""
    _, route, pose = _nets(tiny_config())
    x, _ = network_inputs(synthetic_batch(B=4, seed=2))
    cond = route.encode(x).detach()
    g = torch.Generator().manual_seed(0)
    first = pose_loss(pose(x, cond, g), x)[1]
    _steps(pose.parameters(), lambda: pose_loss(pose(x, cond, g), x)[0], n=20)
    last = pose_loss(pose(x, cond, g), x)[1]
    for term in ("joint", "vert", "theta", "state", "phase"):
        assert last[term] < first[term], (term, float(first[term]), float(last[term]))
