"""Losses: subset skinning is exact, the body-model terms vanish at the recorded pose and carry
gradients to θ̂p through the pose prior, the KL term is the closed form."""
import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, BodyParams, smplx_to_world
from demos_ros.core.body.prior import VPoser
from demos_ros.core.body.skinning import SkinningTables, farthest_point_subset, full_rotations, skin
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.nets.losses import PoseLoss, kl_divergence
from demos_ros.core.nets.posenet import PoseOutput
from nets_samples import synthetic_batch

torch.set_num_threads(1)


def test_subset_skinning_equals_the_body_model():
    bm = BodyModel.build()
    ids = farthest_point_subset(bm, 300)
    assert len(np.unique(ids)) == 300
    tables = SkinningTables.from_body_model(bm, ids)
    g = torch.Generator().manual_seed(0)
    N = 3
    body = 0.4 * torch.randn(N, 21, 3, generator=g)
    hands = 0.3 * torch.randn(N, 2, 15, 3, generator=g)
    betas = torch.randn(N, 10, generator=g)
    t = torch.randn(N, 3, generator=g)
    r6 = rotations.axis_angle_to_rot6d(torch.randn(N, 3, generator=g))
    ref = bm.forward(BodyParams(t=t, r=r6, betas=betas, body_pose=body, hand_pose=hands))
    joints, verts = skin(tables, betas, full_rotations(rotations.axis_angle_to_matrix(body), hands))
    R = rotations.rot6d_to_matrix(r6)
    torch.testing.assert_close(smplx_to_world(joints, joints[:, 0], R, t), ref.joints, atol=2e-5, rtol=0)
    torch.testing.assert_close(smplx_to_world(verts, joints[:, 0], R, t), ref.vertices[:, ids], atol=2e-5, rtol=0)


def test_pose_loss_vanishes_at_the_recorded_pose_and_has_gradients():
    torch.manual_seed(0)
    loss = PoseLoss.build(BodyModel.build(), VPoser().eval())
    x, _ = network_inputs(synthetic_batch(B=2))
    logits = torch.nn.functional.one_hot(x.state, 4).float() * 30.0
    perfect = PoseOutput(pose=x.pose.clone().requires_grad_(True), state_logits=logits, state_prob=logits.softmax(-1),
                         omega=x.omega, phase=x.phase, mu=torch.zeros(2, 64), log_sigma=torch.zeros(2, 64))
    total, terms = loss(perfect, x)
    for name in ("kl", "joint", "vert", "theta", "phase"):
        assert float(terms[name]) < 1e-6, name
    off = PoseOutput(**{**perfect.__dict__, "pose": (x.pose + 0.3).requires_grad_(True)})
    total, terms = loss(off, x)
    assert float(terms["joint"]) > 1e-3 and float(terms["vert"]) > 1e-3
    total.backward()
    grad = off.pose.grad                                                          # (B, K, 56)
    assert torch.isfinite(grad).all() and grad[..., :32].abs().sum() > 0 and grad[..., 32:].abs().sum() > 0
    assert loss.tables.vertex_ids.shape == (512,)


def test_kl_closed_form():
    mu, log_sigma = torch.randn(5, 8), 0.3 * torch.randn(5, 8)
    q = torch.distributions.Normal(mu, log_sigma.exp())
    ref = torch.distributions.kl_divergence(q, torch.distributions.Normal(0.0, 1.0)).mean()
    torch.testing.assert_close(kl_divergence(mu, log_sigma), ref)


def test_velocity_term_ties_the_first_frame_to_the_current_body():
    torch.manual_seed(0)
    body_model, prior = BodyModel.build(), VPoser().eval()
    x, _ = network_inputs(synthetic_batch(B=2))
    logits = torch.nn.functional.one_hot(x.state, 4).float() * 30.0
    base = dict(state_logits=logits, state_prob=logits.softmax(-1), omega=x.omega, phase=x.phase,
                mu=torch.zeros(2, 64), log_sigma=torch.zeros(2, 64))
    paper = PoseLoss.build(body_model, prior)                       # velocity_weight 0: the paper's L_pose
    _, terms = paper(PoseOutput(pose=x.pose.clone(), **base), x)
    assert "vel" not in terms
    loss = PoseLoss(paper.prior, paper.tables, body_model.hand_components, paper.lambdas, velocity_weight=10.0)
    _, terms = loss(PoseOutput(pose=x.pose.clone(), **base), x)
    assert float(terms["vel"]) < 1e-6                                # the recorded motion has no excess step
    off = PoseOutput(pose=(x.pose + 0.3).requires_grad_(True), **base)
    total, terms = loss(off, x)
    assert float(terms["vel"]) > 1e-4
    total.backward()
    assert torch.isfinite(off.pose.grad).all() and off.pose.grad.abs().sum() > 0
    # in joint space: frames all off by the same 5 cm cost only the step from J_0 to Ĵ_1 ...
    with torch.no_grad():
        joints = loss.body_points(x.pose, x.betas, x.route_t, x.route_r)[0]           # (B, K, 55, 3)
    K = joints.shape[1]
    steady = float(loss.velocity_loss(joints + 0.05, joints, x))
    assert abs(steady - 0.05 / K) < 1e-6
    # ... while a prediction alternating ±5 cm about the recorded one costs every step
    sign = torch.ones(1, K, 1, 1)
    sign[:, 1::2] = -1.0
    jitter = float(loss.velocity_loss(joints + 0.05 * sign, joints, x))
    assert jitter > 0.09
