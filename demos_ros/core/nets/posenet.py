"""PoseNet (§3.3, Fig. 5): a CVAE over the pose sequence P̂_{1:k} = (θ̂p, θ̂h)_{1:k}.

Condition ``f_c^p = f_s ⊕ f_g ⊕ f_sp ⊕ f_r``: the tick's
:class:`~demos_ros.core.nets.routenet.RouteCondition` (computed once by
RouteNet and shared) plus the route feature ``f_r (B, 64) = MLP(R_{1:k})``.
The encoder reads ``P_{1:k}`` and gives ``μ^p, log σ^p (B, 64)``.  The
decoder, with ``z^p``:

1. an LSTM frame-wise route query ``q_{1:k} (B, K, Q)`` whose state starts
   from ``(f_c^p, z^p)`` and which reads each route frame ``R_i`` and the
   relative transform ``Δ_i`` from ``R_{i-1}`` to ``R_i`` (``R_0`` = the
   start) -> state probabilities ``ŝ_{1:k} (B, K, NUM_STATES)`` (softmax);
2. phase steps ``ω̂_i = ω_max · sigmoid(MLP(Δ_i ⊕ q_i ⊕ β))`` -- the relative
   transforms, not the route itself, and β because cadence follows leg
   length (a choice beyond the paper) -- and the phase
   ``p̂_i = (p_0 + Σ_{j≤i} ω̂_j) mod 1``;
3. a mixture of experts whose blend weights are ``α_i = Σ_c ŝ_i^c α^c``
   (``α^c`` = softmax of a learned ``(NUM_STATES, E)`` table), fed with
   ``f_c^p ⊕ z^p ⊕ P_0`` (the same for every frame) and ``R_i ⊕ sin/cos 2πp̂_i
   ⊕ i/k`` (per frame), predicting ``P̂_i = P_0 + expert output``.

Speed (PLATFORM.md "Network cost"): the experts are stacked weights
``(in, E, out)`` evaluated by one matmul per layer, never a Python loop over experts or
frames; the first expert layer is split into its frame-constant part
(``f_c^p ⊕ z^p ⊕ P_0``, 1 000+ numbers: computed once per body) and its
per-frame part (12 numbers), and blending each layer's expert outputs with
α_i equals blending the experts' weights (MANN) because each layer is linear
before its activation.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import torch
from torch import nn
from torch.nn import functional as F

from demos_ros.core import rotations
from demos_ros.core.constants import HORIZON, NUM_BETAS, NUM_STATES, START_POSE_DIM
from demos_ros.core.nets.checkpoint import ConfiguredNetwork
from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.encoders import ROUTE_FRAME_DIM, mlp
from demos_ros.core.nets.goalnet import reparameterise
from demos_ros.core.nets.inputs import NetInputs
from demos_ros.core.nets.routenet import RouteCondition

__all__ = ["MixtureOfExperts", "PoseNet", "PoseOutput", "relative_transforms"]

FRAME_INPUT_DIM = ROUTE_FRAME_DIM + 2 + 1      # R_i, sin/cos 2π p̂_i, i/k


def relative_transforms(r0: torch.Tensor, route_t: torch.Tensor, route_r: torch.Tensor) -> torch.Tensor:
    """(B, K, 9) Δ_i = (R_{i-1}^T (t_i - t_{i-1}), 6-D of R_{i-1}^T R_i), route frame 0 = the start (t = 0, r0)."""
    B, K, _ = route_t.shape
    R = rotations.rot6d_to_matrix(torch.cat([r0[:, None], route_r], 1))    # (B, K+1, 3, 3)
    t = torch.cat([torch.zeros_like(route_t[:, :1]), route_t], 1)          # (B, K+1, 3)
    Rp = R[:, :-1].transpose(-1, -2)                                       # (B, K, 3, 3) R_{i-1}^T
    dt = (Rp @ (t[:, 1:] - t[:, :-1])[..., None])[..., 0]                  # (B, K, 3)
    dR = rotations.matrix_to_rot6d(Rp @ R[:, 1:])                          # (B, K, 6)
    return torch.cat([dt, dR], -1)


class MixtureOfExperts(nn.Module):
    """E expert MLPs blended per frame, ``(x_const (B, Dc), x_frame (B, K, Df), α (B, K, E)) -> (B, K, out)``.

    Layer l gives ``h_l = act(Σ_e α_e (W_e h_{l-1} + b_e))``.  The weights of
    all experts are stored side by side, ``(in, E, out)``, so one matmul
    evaluates every expert and one batched ``(1, E) @ (E, out)`` product per
    frame blends them.  The first layer's input is ``x_const ⊕ x_frame``; its
    constant part ``u_e = W_e^c x_const + b_e`` is multiplied once per body and
    blended per frame as ``α_i @ u`` (a ``(K, E) @ (E, H)`` product per body),
    and its 12-number per-frame part is blended before the product:
    ``Σ_e α_e W_e^f x = (α ⊗ x) @ [W_1^f; …; W_E^f]``, one ``(BK, E·12) @ (E·12, H)``
    matmul instead of every expert's ``(BK, E, H)`` output (a third of the
    mixture's time at batch 8).
    """

    def __init__(self, const_dim: int, frame_dim: int, hidden: Sequence[int], out_dim: int, num_experts: int) -> None:
        super().__init__()
        E = num_experts
        sizes = [*hidden, out_dim]
        fan_in = const_dim + frame_dim
        self.w0_const = nn.Parameter(torch.randn(const_dim, E, sizes[0]) / math.sqrt(fan_in))
        self.w0_frame = nn.Parameter(torch.randn(frame_dim, E, sizes[0]) / math.sqrt(fan_in))
        self.b0 = nn.Parameter(torch.zeros(E, sizes[0]))
        self.weights = nn.ParameterList([nn.Parameter(torch.randn(a, E, b) / math.sqrt(a))
                                         for a, b in zip(sizes[:-1], sizes[1:])])
        self.biases = nn.ParameterList([nn.Parameter(torch.zeros(E, b)) for b in sizes[1:]])
        self.num_experts = E

    @staticmethod
    def _experts(h: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """(N, in) @ every expert of ``w (in, E, out)`` -> (N, E, out)."""
        I, E, O = w.shape
        return (h @ w.reshape(I, E * O)).reshape(h.shape[0], E, O)

    def forward(self, x_const: torch.Tensor, x_frame: torch.Tensor, alpha: torch.Tensor) -> torch.Tensor:
        B, K, Df = x_frame.shape
        E = self.num_experts
        u = self._experts(x_const, self.w0_const) + self.b0                     # (B, E, H0) once per body
        h = torch.bmm(alpha, u).reshape(B * K, -1)                              # (BK, H0) Σ_e α_e u_e
        ax = (alpha[..., :, None] * x_frame[..., None, :]).reshape(B * K, E * Df)   # (BK, E·Df) α ⊗ x
        w0f = self.w0_frame.transpose(0, 1).reshape(E * Df, -1)                 # (E·Df, H0) [W_1^f; …; W_E^f]
        h = torch.addmm(h, ax, w0f)                                             # (BK, H0) blended
        a = alpha.reshape(B * K, 1, E)                                          # (BK, 1, E)
        for w, b in zip(self.weights, self.biases):
            y = self._experts(F.elu(h), w) + b                                  # (BK, E, out)
            h = torch.bmm(a, y)[:, 0]                                           # (BK, out)
        return h.reshape(B, K, -1)                                              # (B, K, out)


@dataclass
class PoseOutput:
    """PoseNet prediction for K frames."""

    pose: torch.Tensor                         # (B, K, 56) P̂ = θ̂p ⊕ θ̂h
    state_logits: torch.Tensor                 # (B, K, NUM_STATES)
    state_prob: torch.Tensor                   # (B, K, NUM_STATES) ŝ, sums to 1
    omega: torch.Tensor                        # (B, K) ω̂, cycles/frame, in [0, ω_max)
    phase: torch.Tensor                        # (B, K) p̂ in [0, 1)
    mu: Optional[torch.Tensor] = None          # (B, 64) μ^p (training)
    log_sigma: Optional[torch.Tensor] = None   # (B, 64) log σ^p (training)


class PoseNet(ConfiguredNetwork, nn.Module):
    """Pose network; see the module docstring.  ``scene_dim`` and ``goal_dim`` are the sizes of
    the :class:`RouteCondition` it reads (``route_net.condition_dim``)."""

    def __init__(self, scene_dim: int, goal_dim: int, route_feature: int = 64, latent_dim: int = 64,
                 pose_feature: int = 256, hidden: int = 256, query_dim: int = 128, phase_hidden: int = 64,
                 omega_max: float = 0.1, num_experts: int = NUM_STATES, expert_hidden: Sequence[int] = (256, 256),
                 horizon: int = HORIZON) -> None:
        super().__init__()
        K = horizon
        self.horizon, self.latent_dim, self.omega_max = K, latent_dim, float(omega_max)
        self.route_mlp = mlp([K * ROUTE_FRAME_DIM, hidden, route_feature], final_activation=True)   # f_r
        cond_dim = scene_dim + goal_dim + START_POSE_DIM + route_feature                           # f_c^p
        self.cond_dim = cond_dim
        self.pose_encoder = mlp([K * START_POSE_DIM, pose_feature], final_activation=True)
        self.posterior = mlp([cond_dim + pose_feature, hidden, 2 * latent_dim])                    # μ^p, log σ^p
        self.query_init = nn.Linear(cond_dim + latent_dim, 2 * query_dim)
        self.query = nn.LSTM(2 * ROUTE_FRAME_DIM, query_dim, batch_first=True)
        self.state_head = nn.Linear(query_dim, NUM_STATES)
        self.phase_head = mlp([ROUTE_FRAME_DIM + query_dim + NUM_BETAS, phase_hidden, 1])
        gate = torch.zeros(NUM_STATES, num_experts)
        if num_experts == NUM_STATES:
            gate += 4.0 * torch.eye(NUM_STATES)                                   # start as one expert per state
        else:
            gate += 0.1 * torch.randn(NUM_STATES, num_experts)
        self.gate_logits = nn.Parameter(gate)                                     # softmax rows: α^c
        self.experts = MixtureOfExperts(cond_dim + latent_dim + START_POSE_DIM, FRAME_INPUT_DIM, expert_hidden,
                                        START_POSE_DIM, num_experts)
        self.register_buffer("frame_time", torch.arange(1, K + 1, dtype=torch.float32) / K, persistent=False)

    @classmethod
    def build(cls, cfg: NetsConfig, scene_dim: Optional[int] = None, goal_dim: Optional[int] = None) -> "PoseNet":
        """From a typed :class:`NetsConfig`; the condition sizes default to those of ``RouteNet.build(cfg)``."""
        s = cfg.scene
        if scene_dim is None:
            scene_dim = s.f_p_dim * s.use_points + s.f_a_dim * s.use_sap + s.f_b_dim * s.use_bep
        p = cfg.pose
        net = cls(scene_dim, goal_dim if goal_dim is not None else cfg.route.goal_feature, p.route_feature,
                  p.latent_dim, p.pose_feature, p.hidden, p.query_dim, p.phase_hidden, p.omega_max, p.num_experts,
                  p.expert_hidden)
        net.config = cfg
        return net


    # -- parts -------------------------------------------------------------------------
    def condition(self, c: RouteCondition, route_t: torch.Tensor, route_r: torch.Tensor) -> torch.Tensor:
        """f_c^p (B, cond_dim) = f_s ⊕ f_g ⊕ f_sp ⊕ f_r(R_{1:k})."""
        B = route_t.shape[0]
        f_r = self.route_mlp(torch.cat([route_t, route_r], -1).reshape(B, -1))       # (B, 64) f_r
        return torch.cat([c.f_s, c.f_g, c.f_sp, f_r], -1)

    def encode(self, f_c: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(μ^p, log σ^p), each (B, latent_dim), from f_c^p and P_{1:k} (B, K, 56)."""
        B = pose.shape[0]
        f_pose = self.pose_encoder(pose.reshape(B, -1))                               # (B, pose_feature)
        mu, log_sigma = self.posterior(torch.cat([f_c, f_pose], -1)).chunk(2, -1)
        return mu, log_sigma

    def decode(self, x: NetInputs, c: RouteCondition, f_c: torch.Tensor, z: torch.Tensor,
               route_t: torch.Tensor, route_r: torch.Tensor) -> PoseOutput:
        """States, phases and poses of K frames from (f_c^p, z^p) along the route R_{1:k}."""
        B, K, _ = route_t.shape
        route = torch.cat([route_t, route_r], -1)                                     # (B, K, 9) R_{1:k}
        delta = relative_transforms(c.r0, route_t, route_r)                           # (B, K, 9) Δ_{1:k}
        h0, c0 = torch.tanh(self.query_init(torch.cat([f_c, z], -1))).chunk(2, -1)    # (B, Q) each
        q, _ = self.query(torch.cat([route, delta], -1), (h0[None].contiguous(), c0[None].contiguous()))  # (B, K, Q)
        logits = self.state_head(q)                                                   # (B, K, C)
        s_hat = logits.softmax(-1)                                                    # (B, K, C) ŝ
        betas = x.betas[:, None].expand(B, K, NUM_BETAS)
        omega = self.omega_max * torch.sigmoid(self.phase_head(torch.cat([delta, q, betas], -1))[..., 0])  # (B, K)
        phase = torch.remainder(x.phase0[:, None] + omega.cumsum(1), 1.0)            # (B, K) p̂
        phase = torch.where(phase >= 1.0, phase - 1.0, phase)
        alpha = s_hat @ self.gate_logits.softmax(-1)                                  # (B, K, E) α_i = Σ_c ŝ_i^c α^c
        angle = 2.0 * math.pi * phase
        frame = torch.cat([route, angle.sin()[..., None], angle.cos()[..., None],
                           self.frame_time[None, :K, None].expand(B, K, 1)], -1)      # (B, K, 12)
        const = torch.cat([f_c, z, x.start_pose], -1)                                 # (B, Dc) f_c^p ⊕ z^p ⊕ P_0
        pose = x.start_pose[:, None] + self.experts(const, frame, alpha)              # (B, K, 56) P̂_{1:k}
        return PoseOutput(pose, logits, s_hat, omega, phase)

    # -- passes ------------------------------------------------------------------------
    def forward(self, x: NetInputs, c: RouteCondition, generator: Optional[torch.Generator] = None) -> PoseOutput:
        """Training pass on the recorded route and pose (z^p from the posterior)."""
        if x.route_t is None or x.pose is None:
            raise ValueError("PoseNet.forward: the inputs carry no recorded route or pose; use sample() at inference")
        f_c = self.condition(c, x.route_t, x.route_r)
        mu, log_sigma = self.encode(f_c, x.pose)
        out = self.decode(x, c, f_c, reparameterise(mu, log_sigma, generator), x.route_t, x.route_r)
        out.mu, out.log_sigma = mu, log_sigma
        return out

    def sample(self, x: NetInputs, c: RouteCondition, route_t: torch.Tensor, route_r: torch.Tensor,
               generator: Optional[torch.Generator] = None) -> PoseOutput:
        """Inference along a (predicted) route ``(B, K, 3), (B, K, 6)``: z^p ~ N(0, I) from ``generator``."""
        f_c = self.condition(c, route_t, route_r)
        z = torch.randn(f_c.shape[0], self.latent_dim, generator=generator, dtype=f_c.dtype, device=f_c.device)
        return self.decode(x, c, f_c, z, route_t, route_r)
