"""Trained networks as rows of the evaluation: predicting and sampling with a loaded set.

A row is a :class:`~demos_ros.core.nets.bundle.Networks` set (GoalNet,
RouteNet, PoseNet and the pose prior that decodes θ̂p), loaded by
:func:`demos_ros.core.nets.bundle.load_networks`::

    nets = load_networks("/tmp/ckpt", name="Ours")            # CheckpointError names a missing/corrupt file
    x, frame = network_inputs(batch, nets.prior, nets.num_points)
    m = predict(nets, x, frame)                               # world route, θ̂p, θ̂h (z^p = 0)
    m0 = predict(nets, zero_scene(x, perception_cfg), frame)  # the same networks without the scene

Conventions: given the recorded goal (as in the paper's tables) RouteNet
predicts the route and PoseNet the poses with ``z^p = 0`` -- the mean of its
prior N(0, I), one deterministic prediction per sample; the sampling
diversity draws ``z^g``, ``z^p ~ N(0, I)`` with a seeded ``torch.Generator``.
Outputs go back to the world with :func:`demos_ros.core.nets.inputs.to_world`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from demos_ros.core.constants import BODY_LATENT_DIM, NUM_HAND_PCA
from demos_ros.core.nets.bundle import Networks
from demos_ros.core.nets.inputs import BodyFrame, NetInputs, to_world
from demos_ros.core.nets.posenet import PoseOutput
from demos_ros.core.perception import PerceptionConfig

__all__ = ["WorldMotion", "predict", "sample_goals", "sample_poses", "zero_scene"]


def zero_scene(x: NetInputs, perception: PerceptionConfig = PerceptionConfig()) -> NetInputs:
    """``x`` with every scene input replaced by its empty value: SAP bins at ``sap_empty_depth``,
    BEP bins at ``C0 - bep_empty_depth`` (what perception writes where it saw no point), both masks
    False, scene points zero and masked out.  The body, goal and route inputs are unchanged."""
    out = {}
    if x.sap is not None:
        out["sap"] = torch.full_like(x.sap, perception.sap_empty_depth)
        out["sap_mask"] = torch.zeros_like(x.sap, dtype=torch.bool)
    if x.bep is not None:
        out["bep"] = torch.full_like(x.bep, perception.C0 - perception.bep_empty_depth)
        out["bep_mask"] = torch.zeros_like(x.bep, dtype=torch.bool)
    if x.points is not None:
        out["points"] = torch.zeros_like(x.points)
        out["points_mask"] = torch.zeros(x.points.shape[:2], dtype=torch.bool)
    return dataclasses.replace(x, **out)


@dataclass(frozen=True)
class WorldMotion:
    """A hypothesised motion of K frames in the world (numpy, float32)."""

    t: np.ndarray          # (B, K, 3) world pelvis t̂, m
    r6: np.ndarray         # (B, K, 6) world root orientation r̂, 6-D (raw)
    latent: np.ndarray     # (B, K, 32) θ̂p
    hand: np.ndarray       # (B, K, 2, 12) θ̂h, left then right
    state: np.ndarray      # (B, K) int64 most probable anchor state of ŝ
    phase: np.ndarray      # (B, K) p̂ in [0, 1)


def _world_motion(frame: BodyFrame, t_hat: torch.Tensor, r_hat: torch.Tensor, out: PoseOutput) -> WorldMotion:
    B, K, _ = out.pose.shape
    tw, rw = to_world(frame, t_hat, r_hat)                                             # (B, K, 3), (B, K, 6)
    latent = out.pose[..., :BODY_LATENT_DIM]                                           # (B, K, 32) θ̂p
    hand = out.pose[..., BODY_LATENT_DIM:].reshape(B, K, 2, NUM_HAND_PCA)              # (B, K, 2, 12) θ̂h
    return WorldMotion(*(a.detach().float().numpy() for a in (tw, rw, latent, hand)),
                       state=out.state_prob.argmax(-1).numpy(), phase=out.phase.detach().float().numpy())


def predict(nets: Networks, x: NetInputs, frame: BodyFrame, z: Optional[torch.Tensor] = None) -> WorldMotion:
    """Route (RouteNet, recorded goal in ``x``) and poses (PoseNet with ``z (B, latent)``, default 0) in the world."""
    with torch.no_grad():
        cond = nets.route.encode(x)
        t_hat, r_hat = nets.route.decode(cond)                                         # (B, K, 3), (B, K, 6)
        f_c = nets.pose.condition(cond, t_hat, r_hat)                                  # (B, cond) f_c^p
        if z is None:
            z = torch.zeros(f_c.shape[0], nets.pose.latent_dim, dtype=f_c.dtype)      # (B, 64) mean of N(0, I)
        out = nets.pose.decode(x, cond, f_c, z, t_hat, r_hat)
    return _world_motion(frame, t_hat, r_hat, out)


def sample_goals(nets: Networks, x: NetInputs, frame: BodyFrame, S: int, generator: torch.Generator) -> np.ndarray:
    """``(B, S, 3)`` world goal positions t̂_g, S GoalNet samples (z^g ~ N(0, I)) per condition."""
    goals = []
    with torch.no_grad():
        for _ in range(S):
            g = nets.goal.sample(x, generator)
            tw, _ = to_world(frame, g.t, g.r)                                          # (B, 3)
            goals.append(tw.float().numpy())
    return np.stack(goals, 1)                                                          # (B, S, 3)


def sample_poses(nets: Networks, x: NetInputs, frame: BodyFrame, S: int,
                 generator: torch.Generator) -> list[WorldMotion]:
    """S PoseNet samples (z^p ~ N(0, I)) per condition along RouteNet's route for the recorded goal."""
    B = x.batch_size
    return [predict(nets, x, frame, torch.randn(B, nets.pose.latent_dim, generator=generator)) for _ in range(S)]
