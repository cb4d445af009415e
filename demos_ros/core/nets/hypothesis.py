"""One synthesis tick of the networks: RouteNet then PoseNet on shared condition features.

    x, frame = network_inputs(batch_or_tick_dict)      # body frame (demos_ros.core.nets.inputs)
    h = hypothesise(route_net, pose_net, x, generator)
    t_world, r_world = to_world(frame, h.route_t, h.route_r)

The scene encoder and the start-goal LSTM run once (``route_net.encode``);
PoseNet reads the same :class:`~demos_ros.core.nets.routenet.RouteCondition`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import torch

from demos_ros.core.nets.inputs import NetInputs
from demos_ros.core.nets.posenet import PoseNet, PoseOutput
from demos_ros.core.nets.routenet import RouteNet

__all__ = ["Hypothesis", "hypothesise"]


@dataclass
class Hypothesis:
    """A hypothesised motion Ŝ_T = (R̂, P̂)_{1:k}, body frame."""

    route_t: torch.Tensor     # (B, K, 3) t̂, m
    route_r: torch.Tensor     # (B, K, 6) r̂, 6-D
    pose: PoseOutput          # P̂ (B, K, 56), ŝ, ω̂, p̂


def hypothesise(route_net: RouteNet, pose_net: PoseNet, x: NetInputs,
                generator: Optional[torch.Generator] = None) -> Hypothesis:
    """Route and poses for the goal in ``x`` (recorded, or sampled by GoalNet), z^p drawn with ``generator``."""
    cond = route_net.encode(x)
    t_hat, r_hat = route_net.decode(cond)
    return Hypothesis(t_hat, r_hat, pose_net.sample(x, cond, t_hat, r_hat, generator))
