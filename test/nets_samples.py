"""Tiny synthetic DemosDataset batches, a tiny network configuration and tiny saved network sets for the tests."""
import math
from pathlib import Path

import torch

from demos_ros.core import rotations
from demos_ros.core.body.prior import VPoser
from demos_ros.core.constants import BODY_LATENT_DIM, HORIZON, NUM_BETAS, NUM_HAND_PCA, NUM_STATES
from demos_ros.core.nets import bundle
from demos_ros.core.nets.checkpoint import save_network
from demos_ros.core.nets.config import GoalNetConfig, LossConfig, NetsConfig, PoseNetConfig, RouteNetConfig, SceneConfig
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet

K = HORIZON
POINTS = 96


def tiny_config(**scene) -> NetsConfig:
    """A few thousand parameters per network: for optimisation steps in tests."""
    return NetsConfig(
        scene=SceneConfig(num_points=64, point_widths=(16,), f_p_dim=16, sap_channels=(8,), f_a_dim=32,
                          bep_channels=(8, 8), f_b_dim=16, **scene),
        goal=GoalNetConfig(cond_dim=32, goal_feature=32, latent_dim=8, hidden=64),
        route=RouteNetConfig(goal_feature=32, hidden=(64,)),
        pose=PoseNetConfig(route_feature=16, latent_dim=8, pose_feature=32, hidden=64, query_dim=16,
                           phase_hidden=16, expert_hidden=(32,)),
        loss=LossConfig(vert_subset=64))


def synthetic_batch(B: int = 4, seed: int = 0) -> dict:
    """A batch with every key of a DemosDataset batch (latents, stored maps and a cloud crop):
    bodies walking along random headings in the world."""
    g = torch.Generator().manual_seed(seed)
    yaw = (torch.rand(B, generator=g) * 2 - 1) * math.pi
    tilt = rotations.axis_angle_to_matrix(0.1 * torch.randn(B, 3, generator=g))          # (B, 3, 3)
    R0 = rotations.matrix_from_yaw(yaw) @ tilt
    t0 = torch.randn(B, 3, generator=g) * 3
    i = torch.arange(1, K + 1) / 30.0                                                     # (K,) s
    speed = 0.5 + torch.rand(B, generator=g)
    fwd = R0[:, :, 0] * torch.tensor([1.0, 1.0, 0.0])                                     # heading direction
    route_t = t0[:, None] + speed[:, None, None] * i[None, :, None] * fwd[:, None]       # (B, K, 3)
    turn = rotations.matrix_from_yaw(0.3 * i[None] * torch.randn(B, 1, generator=g))     # (B, K, 3, 3)
    route_R = turn @ R0[:, None]
    phase = torch.remainder(torch.rand(B, 1, generator=g) + 0.03 * torch.arange(K + 1), 1.0)
    state = torch.randint(0, NUM_STATES, (B, 1), generator=g).expand(B, K).clone()
    return {
        "t0": t0, "r0": rotations.matrix_to_rot6d(R0), "betas": torch.randn(B, NUM_BETAS, generator=g),
        "pose0": 0.2 * torch.randn(B, 21, 3, generator=g),
        "latent0": torch.randn(B, BODY_LATENT_DIM, generator=g),
        "hand0": torch.randn(B, 2, NUM_HAND_PCA, generator=g),
        "state0": state[:, 0].clone(), "phase0": phase[:, 0], "omega0": torch.full((B,), 0.03),
        "goal_t": route_t[:, -1] + torch.randn(B, 3, generator=g), "goal_r": rotations.matrix_to_rot6d(route_R[:, -1]),
        "goal_state": state[:, -1].clone(),
        "route_t": route_t, "route_r": rotations.matrix_to_rot6d(route_R),
        "pose": 0.2 * torch.randn(B, K, 21, 3, generator=g),
        "latent": torch.randn(B, 1, BODY_LATENT_DIM, generator=g) + 0.1 * torch.randn(B, K, BODY_LATENT_DIM, generator=g),
        "hand": torch.randn(B, K, 2, NUM_HAND_PCA, generator=g),
        "state": state, "phase": phase[:, 1:], "omega": torch.full((B, K), 0.03),
        "sap": 5 * torch.rand(B, 36, 18, generator=g), "sap_mask": torch.rand(B, 36, 18, generator=g) > 0.2,
        "bep": torch.rand(B, 41, 41, generator=g) - 0.5, "bep_mask": torch.rand(B, 41, 41, generator=g) > 0.2,
        "cloud": t0[:, None] + 2 * torch.randn(B, POINTS, 3, generator=g),
        "cloud_mask": torch.arange(POINTS)[None].expand(B, POINTS) < POINTS - 8,
    }


def tiny_networks(seed: int = 0) -> bundle.Networks:
    """Tiny untrained GoalNet, RouteNet, PoseNet (:func:`tiny_config`) and a 32-wide prior, in eval mode."""
    torch.manual_seed(seed)
    cfg = tiny_config()
    return bundle.Networks("tiny", None, GoalNet.build(cfg).eval(), RouteNet.build(cfg).eval(),
                           PoseNet.build(cfg).eval(), VPoser(num_neurons=32).eval())


def save_tiny_set(directory, seed: int = 0, manifest: bool = False):
    """Tiny untrained GoalNet, RouteNet, PoseNet and a 32-wide prior saved as a networks directory
    (:mod:`demos_ros.core.nets.bundle` layout; with ``manifest`` its SHA256SUMS too)."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    cfg = tiny_config()
    save_network(GoalNet.build(cfg), d / bundle.GOAL_FILE)
    save_network(RouteNet.build(cfg), d / bundle.ROUTE_FILE)
    save_network(PoseNet.build(cfg), d / bundle.POSE_FILE)
    torch.save(VPoser(num_neurons=32).state_dict(), d / bundle.PRIOR_FILE)
    if manifest:
        bundle.write_manifest(d)
    return d
