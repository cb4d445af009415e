"""RouteNet (§3.3, Fig. 4b): f_s ⊕ f_g ⊕ f_sp -> MLPs -> R̂_{1:k} = (t̂, r̂)_{1:k}, body frame.

The condition features are split from the route head so that one tick
computes them once and PoseNet reuses them::

    cond = route_net.encode(x)          # RouteCondition: f_s (scene), f_g (LSTM start-goal), f_sp
    t_hat, r_hat = route_net.decode(cond)                 # (B, K, 3), (B, K, 6)
    pose = pose_net.sample(x, cond, t_hat, r_hat, generator)

``r̂`` is predicted as an offset from ``r_0`` (raw 6-D, not orthonormalised).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from demos_ros.core.constants import HORIZON, START_POSE_DIM
from demos_ros.core.nets.checkpoint import ConfiguredNetwork
from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.encoders import ROUTE_FRAME_DIM, SceneEncoder, StartGoalEncoder, mlp
from demos_ros.core.nets.inputs import NetInputs

__all__ = ["RouteCondition", "RouteNet"]


@dataclass
class RouteCondition:
    """The per-tick condition features shared by RouteNet and PoseNet."""

    f_s: torch.Tensor      # (B, S) scene feature f_p ⊕ f_a ⊕ f_b
    f_g: torch.Tensor      # (B, 256) start-goal moving feature (LSTM)
    f_sp: torch.Tensor     # (B, 56) start pose θp ⊕ θh
    r0: torch.Tensor       # (B, 6) start orientation (body frame)

    def detach(self) -> "RouteCondition":
        """The same features cut from the graph (PoseNet trained on a frozen RouteNet encoder)."""
        return RouteCondition(self.f_s.detach(), self.f_g.detach(), self.f_sp.detach(), self.r0.detach())


class RouteNet(ConfiguredNetwork, nn.Module):
    """Route network; see the module docstring."""

    def __init__(self, scene: SceneEncoder, start_goal: StartGoalEncoder, hidden: tuple[int, ...] = (512, 512),
                 horizon: int = HORIZON) -> None:
        super().__init__()
        self.scene = scene
        self.start_goal = start_goal
        self.horizon = horizon
        self.head = mlp([scene.out_dim + start_goal.out_dim + START_POSE_DIM, *hidden, horizon * ROUTE_FRAME_DIM])

    @classmethod
    def build(cls, cfg: NetsConfig) -> "RouteNet":
        """From a typed :class:`NetsConfig` (kept as ``.config`` for checkpoints)."""
        net = cls(SceneEncoder.build(cfg.scene), StartGoalEncoder(cfg.route.goal_feature), cfg.route.hidden)
        net.config = cfg
        return net


    @property
    def condition_dim(self) -> tuple[int, int]:
        """(f_s size, f_g size) of :class:`RouteCondition` (what PoseNet is built for)."""
        return self.scene.out_dim, self.start_goal.out_dim

    def encode(self, x: NetInputs) -> RouteCondition:
        """The condition features of a tick (needs the goal: recorded, or sampled by GoalNet)."""
        if x.goal_t is None or x.goal_r is None:
            raise ValueError("RouteNet.encode: the inputs carry no goal (goal_t, goal_r); sample one with GoalNet")
        return RouteCondition(self.scene(x), self.start_goal(x.r0, x.goal_t, x.goal_r), x.start_pose, x.r0)

    def decode(self, c: RouteCondition) -> tuple[torch.Tensor, torch.Tensor]:
        """-> t̂_{1:k} (B, K, 3) m and r̂_{1:k} (B, K, 6), body frame."""
        B = c.f_s.shape[0]
        out = self.head(torch.cat([c.f_s, c.f_g, c.f_sp], -1)).reshape(B, self.horizon, ROUTE_FRAME_DIM)  # (B, K, 9)
        return out[..., :3], out[..., 3:] + c.r0[:, None, :]

    def forward(self, x: NetInputs) -> tuple[torch.Tensor, torch.Tensor]:
        return self.decode(self.encode(x))
