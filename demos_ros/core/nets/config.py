"""Settings of the DEMOS networks: section ``nets`` of ``config/nets.yaml``.

One frozen dataclass per network and one for the losses, gathered in
:class:`NetsConfig`::

    cfg = NetsConfig.from_config()                        # config/nets.yaml
    cfg = NetsConfig.from_config(scene={"use_sap": False, "use_bep": False})   # the Backbone scene feature

Sizes the whole project agrees on (k = HORIZON, θp, θh, β, NUM_STATES) come
from :mod:`demos_ros.core.constants`, not from here.  Comments give each
field's meaning and the paper's value (§4.2 "Implementation Details"); "not
given" marks a size the paper does not state.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Iterable

from demos_ros.core.config import load_section_merged

__all__ = ["GoalNetConfig", "LossConfig", "NetsConfig", "PoseNetConfig", "RouteNetConfig", "SceneConfig"]


def _positive(owner: str, **values) -> None:
    for name, v in values.items():
        items = v if isinstance(v, tuple) else (v,)
        if not items or any(x <= 0 for x in items):
            raise ValueError(f"{owner}.{name} must be positive, got {v}")


@dataclass(frozen=True)
class SceneConfig:
    """Scene feature f_s = f_p ⊕ f_a ⊕ f_b (§3.2); the switches give the ablation rows."""

    use_points: bool = True          # f_p, point MLP over local scene points (Backbone = f_p only)
    use_sap: bool = True             # f_a, spherical angular perception (+SAP)
    use_bep: bool = True             # f_b, BEV elevation perception (+BEP)
    num_points: int = 2500           # nearest scene points fed to f_p (paper K1 = 2500)
    point_widths: tuple[int, ...] = (32, 64)    # per-point MLP widths before max pooling (not given;
    # (64, 128) has 4x the multiply-adds per point and makes a batch-8 tick ~15 % slower)
    f_p_dim: int = 128               # f_p size (not given)
    sap_shape: tuple[int, int] = (36, 18)       # L1 longitude x L2 latitude bins (paper 36 x 18)
    sap_channels: tuple[int, ...] = (16, 32, 32)  # spherical conv layer channels (not given)
    sap_kernel: int = 3              # longitude and latitude kernel length, odd (not given)
    sap_pool: tuple[int, int] = (3, 3)          # angular pooling window (longitude, latitude) (not given)
    sap_depth_scale: float = 5.0     # m, SAP depth is divided by this (perception sap_empty_depth)
    f_a_dim: int = 256               # f_a size (paper 256)
    bep_size: int = 41               # M BEV bins per side (paper 41)
    bep_channels: tuple[int, ...] = (16, 32, 32)  # 3x3 stride-2 conv channels (not given)
    f_b_dim: int = 128               # f_b size (paper 128)

    def __post_init__(self) -> None:
        if not (self.use_points or self.use_sap or self.use_bep):
            raise ValueError("nets.scene: at least one of use_points, use_sap, use_bep must be true")
        _positive("nets.scene", num_points=self.num_points, point_widths=self.point_widths,
                  f_p_dim=self.f_p_dim, sap_shape=self.sap_shape, sap_channels=self.sap_channels,
                  sap_pool=self.sap_pool, sap_depth_scale=self.sap_depth_scale, f_a_dim=self.f_a_dim,
                  bep_size=self.bep_size, bep_channels=self.bep_channels, f_b_dim=self.f_b_dim)
        if self.sap_kernel < 1 or self.sap_kernel % 2 == 0:
            raise ValueError(f"nets.scene.sap_kernel must be odd and positive, got {self.sap_kernel}")
        if self.sap_shape[0] % self.sap_pool[0] or self.sap_shape[1] % self.sap_pool[1]:
            raise ValueError(f"nets.scene.sap_pool {self.sap_pool} must divide sap_shape {self.sap_shape}")


@dataclass(frozen=True)
class GoalNetConfig:
    """GoalNet, a CVAE over the goal (t_g, r_g) (§3.3)."""

    cond_dim: int = 128              # f_c^g, goal condition feature (paper 128)
    goal_feature: int = 256          # f_g from {R_0, R_g}, encoder side (paper f_g 256)
    latent_dim: int = 32             # mu^g, sigma^g, z^g (paper 32)
    hidden: int = 256                # MLP width (not given)

    def __post_init__(self) -> None:
        _positive("nets.goal", cond_dim=self.cond_dim, goal_feature=self.goal_feature,
                  latent_dim=self.latent_dim, hidden=self.hidden)


@dataclass(frozen=True)
class RouteNetConfig:
    """RouteNet: f_s ⊕ f_g ⊕ f_sp -> R̂_{1:k} (§3.3)."""

    goal_feature: int = 256          # f_g, LSTM start-goal feature (paper 256)
    hidden: tuple[int, ...] = (512, 512)        # route MLP widths (not given)

    def __post_init__(self) -> None:
        _positive("nets.route", goal_feature=self.goal_feature, hidden=self.hidden)


@dataclass(frozen=True)
class PoseNetConfig:
    """PoseNet, a CVAE with state, phase and a mixture of experts (§3.3)."""

    route_feature: int = 64          # f_r from R_{1:k} (paper 64)
    latent_dim: int = 64             # mu^p, sigma^p, z^p (paper 64)
    pose_feature: int = 256          # encoder feature of P_{1:k} (not given)
    hidden: int = 256                # encoder MLP width (not given)
    query_dim: int = 128             # LSTM frame-wise route query width (not given)
    phase_hidden: int = 64           # phase-step MLP width (not given)
    omega_max: float = 0.1           # cycles/frame, largest predicted phase step (walking ~0.03)
    num_experts: int = 4             # experts (paper: one per anchor state, 4)
    expert_hidden: tuple[int, ...] = (256, 256)  # expert MLP widths (not given)

    def __post_init__(self) -> None:
        _positive("nets.pose", route_feature=self.route_feature, latent_dim=self.latent_dim,
                  pose_feature=self.pose_feature, hidden=self.hidden, query_dim=self.query_dim,
                  phase_hidden=self.phase_hidden, omega_max=self.omega_max, num_experts=self.num_experts,
                  expert_hidden=self.expert_hidden)


@dataclass(frozen=True)
class LossConfig:
    """Weights of L_goal, L_pose and the L_vert vertex subset (§3.3, §4.2)."""

    lambdas: tuple[float, float, float, float, float, float, float] = (0.3, 0.7, 10.0, 10.0, 1.0, 1.0, 1.0)
    # lambda_1..7: KL^g in L_goal; KL^p, joint, vert, theta, state, phase in L_pose
    # (paper {0.3, 0.7, 10, 10, 1, 1, 1}; the Backbone row sets lambda_6 = lambda_7 = 0)
    vert_subset: int = 512           # vertices in L_vert: a farthest-point subset of the rest mesh
    # (paper: all 10 475; 0 = all of them)
    velocity_weight: float = 0.0     # λ_vel of L_vel, the frame-to-frame joint displacement error with
    # P̂_0 = P_0 (beyond the paper: ties frame 1 to the current body and penalises jitter; 0 = off)

    def __post_init__(self) -> None:
        if any(x < 0 for x in self.lambdas):
            raise ValueError(f"nets.loss.lambdas must be >= 0, got {self.lambdas}")
        if not self.velocity_weight >= 0:
            raise ValueError(f"nets.loss.velocity_weight must be >= 0 (0 = off), got {self.velocity_weight}")
        if self.vert_subset < 0:
            raise ValueError(f"nets.loss.vert_subset must be >= 0 (0 = all vertices), got {self.vert_subset}")


@dataclass(frozen=True)
class NetsConfig:
    """Section ``nets``: every network's settings and the losses'."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    goal: GoalNetConfig = field(default_factory=GoalNetConfig)
    route: RouteNetConfig = field(default_factory=RouteNetConfig)
    pose: PoseNetConfig = field(default_factory=PoseNetConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "NetsConfig":
        """Load section ``nets`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`).

        An override of a sub-section is merged into the file's, e.g.
        ``scene={"use_sap": False}`` changes that key only."""
        return load_section_merged(cls, "nets", paths, overrides)
