"""GoalNet (§3.3, Fig. 4a): a CVAE over the goal R̂_g = (t̂_g, r̂_g) in the body frame.

Condition ``f_c^g (B, 128) = MLP(f_s ⊕ start body)`` with the start body
``R_0 ⊕ f_sp ⊕ β`` (orientation, θp ⊕ θh, shape); the encoder side reads the
start-goal moving feature ``f_g = MLP(R_0 ⊕ R_g)`` and gives ``μ^g, log σ^g
(B, 32)``; the decoder maps ``(z^g, f_c^g)`` to ``t̂_g (B, 3)`` and
``r̂_g (B, 6)``.  Training calls ``forward`` (z^g drawn from the posterior
with the reparameterisation trick), inference :meth:`GoalNet.sample`
(z^g ~ N(0, I); a ``torch.Generator`` makes it repeatable).  Outputs are in
the body frame of :mod:`demos_ros.core.nets.inputs` (``to_world`` maps them
back).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch
from torch import nn

from demos_ros.core.constants import NUM_BETAS, ROT6D_DIM, START_POSE_DIM
from demos_ros.core.nets.checkpoint import ConfiguredNetwork
from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.encoders import ROUTE_FRAME_DIM, SceneEncoder, mlp
from demos_ros.core.nets.inputs import NetInputs

__all__ = ["GoalNet", "GoalOutput", "START_BODY_DIM", "reparameterise", "start_body"]

#: The start body R_0 ⊕ f_sp ⊕ β: root orientation (6), θp ⊕ θh (56), shape (10).
START_BODY_DIM = ROT6D_DIM + START_POSE_DIM + NUM_BETAS


def start_body(x: NetInputs) -> torch.Tensor:
    """(B, 72) the start body R_0 ⊕ f_sp ⊕ β (its position is the body-frame origin)."""
    return torch.cat([x.r0, x.start_pose, x.betas], -1)


def reparameterise(mu: torch.Tensor, log_sigma: torch.Tensor,
                   generator: Optional[torch.Generator] = None) -> torch.Tensor:
    """z = μ + σ ε, ε ~ N(0, I) drawn with ``generator`` (differentiable in μ and σ)."""
    eps = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
    return mu + log_sigma.exp() * eps


@dataclass
class GoalOutput:
    """GoalNet prediction (body frame)."""

    t: torch.Tensor                              # (B, 3) t̂_g, m
    r: torch.Tensor                              # (B, 6) r̂_g, 6-D (raw, not orthonormalised)
    mu: Optional[torch.Tensor] = None            # (B, 32) μ^g (training)
    log_sigma: Optional[torch.Tensor] = None     # (B, 32) log σ^g (training)


class GoalNet(ConfiguredNetwork, nn.Module):
    """CVAE goal network; see the module docstring."""

    def __init__(self, scene: SceneEncoder, cond_dim: int = 128, goal_feature: int = 256,
                 latent_dim: int = 32, hidden: int = 256) -> None:
        super().__init__()
        self.scene = scene
        self.latent_dim = latent_dim
        self.condition_mlp = mlp([scene.out_dim + START_BODY_DIM, hidden, cond_dim], final_activation=True)
        self.goal_mlp = mlp([2 * ROUTE_FRAME_DIM, hidden, goal_feature], final_activation=True)   # f_g
        self.posterior = mlp([cond_dim + goal_feature, hidden, 2 * latent_dim])                  # μ^g, log σ^g
        self.decoder = mlp([latent_dim + cond_dim, hidden, hidden, 3 + ROT6D_DIM])

    @classmethod
    def build(cls, cfg: NetsConfig) -> "GoalNet":
        """From a typed :class:`NetsConfig` (kept as ``.config`` for checkpoints)."""
        g = cfg.goal
        net = cls(SceneEncoder.build(cfg.scene), g.cond_dim, g.goal_feature, g.latent_dim, g.hidden)
        net.config = cfg
        return net


    def condition(self, x: NetInputs) -> torch.Tensor:
        """f_c^g (B, cond_dim) from f_s and the start body."""
        return self.condition_mlp(torch.cat([self.scene(x), start_body(x)], -1))

    def encode(self, x: NetInputs, f_c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(μ^g, log σ^g), each (B, latent_dim), from f_c^g and f_g({R_0, R_g})."""
        if x.goal_t is None or x.goal_r is None:
            raise ValueError("GoalNet.encode: the inputs carry no goal (goal_t, goal_r); use sample() at inference")
        R0 = torch.cat([torch.zeros_like(x.goal_t), x.r0], -1)           # (B, 9)
        f_g = self.goal_mlp(torch.cat([R0, x.goal_t, x.goal_r], -1))     # (B, goal_feature) f_g
        mu, log_sigma = self.posterior(torch.cat([f_c, f_g], -1)).chunk(2, -1)
        return mu, log_sigma

    def decode(self, z: torch.Tensor, f_c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(z^g (B, latent), f_c^g) -> (t̂_g (B, 3), r̂_g (B, 6))."""
        out = self.decoder(torch.cat([z, f_c], -1))                       # (B, 9)
        return out[:, :3], out[:, 3:]

    def forward(self, x: NetInputs, generator: Optional[torch.Generator] = None) -> GoalOutput:
        """Training pass: z^g from the posterior of the recorded goal."""
        f_c = self.condition(x)
        mu, log_sigma = self.encode(x, f_c)
        t, r = self.decode(reparameterise(mu, log_sigma, generator), f_c)
        return GoalOutput(t, r, mu, log_sigma)

    def sample(self, x: NetInputs, generator: Optional[torch.Generator] = None) -> GoalOutput:
        """Inference: z^g ~ N(0, I) drawn with ``generator`` -> a goal per body."""
        f_c = self.condition(x)
        z = torch.randn(f_c.shape[0], self.latent_dim, generator=generator, dtype=f_c.dtype, device=f_c.device)
        t, r = self.decode(z, f_c)
        return GoalOutput(t, r)
