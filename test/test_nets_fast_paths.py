"""The fast formulations of the point MLP and of the mixture of experts compute their definitions:
f_p = max over the real points of the point MLP's features (0 for a body with none), and
h_l = act(Σ_e α_e (W_e h_{l-1} + b_e)) layer by layer; values and gradients agree."""
import pytest
import torch
from torch.nn import functional as F

from demos_ros.core.nets.encoders import PointEncoder
from demos_ros.core.nets.posenet import MixtureOfExperts

torch.set_num_threads(1)


def _point_definition(enc: PointEncoder, points, mask):
    h = enc.point_mlp(points)                                   # (B, N, W) >= 0, ReLU last
    h = torch.stack([h[b][mask[b]].amax(0) if mask[b].any() else torch.zeros(h.shape[-1])
                     for b in range(h.shape[0])])               # (B, W) max over real points
    return F.relu(enc.fc(h))


@pytest.mark.parametrize("padding", ["none", "some", "all_of_one_body"])
def test_point_encoder_is_the_masked_max_of_the_point_mlp(padding):
    torch.manual_seed(0)
    enc = PointEncoder(widths=(16, 24), out_dim=8)
    for p in enc.parameters():                                  # biases away from 0, both signs
        p.data += 0.3 * torch.randn_like(p)
    points = torch.randn(3, 50, 3, requires_grad=True)
    mask = torch.ones(3, 50, dtype=torch.bool)
    if padding != "none":
        mask[0, 30:] = False
        mask[2, ::3] = False
    if padding == "all_of_one_body":
        mask[1] = False
    got = enc(points, mask)
    want = _point_definition(enc, points, mask)
    torch.testing.assert_close(got, want, atol=1e-6, rtol=1e-5)
    if padding == "all_of_one_body":
        torch.testing.assert_close(got[1], F.relu(enc.fc.bias))           # f_p of an empty crop: fc(0)
    g_got = torch.autograd.grad(got.square().sum(), [points, *enc.parameters()])
    g_want = torch.autograd.grad(want.square().sum(), [points, *enc.parameters()])
    for a, b in zip(g_got, g_want):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


def _experts_definition(moe: MixtureOfExperts, x_const, x_frame, alpha):
    B, K, _ = x_frame.shape
    x = torch.cat([x_const[:, None].expand(B, K, -1), x_frame], -1)             # (B, K, Dc + Df)
    w0 = torch.cat([moe.w0_const, moe.w0_frame], 0)                              # (Dc + Df, E, H0)
    h = (alpha[..., None] * (torch.einsum("bki,ieo->bkeo", x, w0) + moe.b0)).sum(2)   # (B, K, H0)
    for w, b in zip(moe.weights, moe.biases):
        h = (alpha[..., None] * (torch.einsum("bki,ieo->bkeo", F.elu(h), w) + b)).sum(2)
    return h


def test_mixture_of_experts_blends_every_layer_of_every_expert():
    torch.manual_seed(0)
    moe = MixtureOfExperts(const_dim=20, frame_dim=12, hidden=(16, 16), out_dim=7, num_experts=4)
    for p in moe.parameters():
        p.data += 0.1 * torch.randn_like(p)
    x_const = torch.randn(3, 20, requires_grad=True)
    x_frame = torch.randn(3, 5, 12, requires_grad=True)
    alpha = torch.rand(3, 5, 4).softmax(-1).requires_grad_()
    got = moe(x_const, x_frame, alpha)
    want = _experts_definition(moe, x_const, x_frame, alpha)
    assert got.shape == (3, 5, 7)
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-4)
    inputs = [x_const, x_frame, alpha, *moe.parameters()]
    for a, b in zip(torch.autograd.grad(got.square().sum(), inputs), torch.autograd.grad(want.square().sum(), inputs)):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)
