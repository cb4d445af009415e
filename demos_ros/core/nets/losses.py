"""Training losses of GoalNet, RouteNet and PoseNet (§3.3), in the body frame.

    L_goal  = |t_g - t̂_g| + |r_g - r̂_g| + λ1 L_KL^g
    L_route = Σ_i |t_i - t̂_i| + |r_i - r̂_i|
    L_pose  = λ2 L_KL^p + λ3 L_joint + λ4 L_vert + λ5 L_θ + λ6 L_state + λ7 L_phase  (+ λ_vel L_vel)

Normalisation (the paper writes sums): every L1 term is the mean absolute
error per number (over the batch, the K frames and the coordinates), so a
term does not grow with K or with the number of vertices kept; the KL terms
``0.5 (σ² + μ² - 1 - 2 log σ)`` are averaged over the batch and the latent
dimensions; L_state is the cross entropy averaged over frames, L_phase the
mean |ω - ω̂|.  Each function returns ``(total, {term: value})`` with the
unweighted terms detached for logging.

L_joint and L_vert go through the body model, differentiably: θ̂p is decoded
by the frozen pose prior (``decode_matrot``, or ``decode`` then Rodrigues), θ̂h
by the hand PCA basis, and the recorded route ``(t_i, r_i)`` and β place the
body (both sides use the recorded route, as in the paper's J(t_i, r_i, β, P̂_i)).
The recorded P_i is decoded the same way, so the terms vanish when P̂ = P.
Vertices: a fixed farthest-point subset of the rest mesh
(``LossConfig.vert_subset``, skinned exactly by
:func:`demos_ros.core.body.skinning.skin`), or all of them with 0.

L_vel (beyond the paper, ``LossConfig.velocity_weight``, 0 = off) is the mean
absolute error of the joints' frame-to-frame displacements, the sequence
starting at the current body J_0 = J(0, R_0, β, P_0) on both sides:

    L_vel = mean | (Ĵ_i − Ĵ_{i−1}) − (J_i − J_{i−1}) |,  i = 1..k,  Ĵ_0 = J_0

L_joint alone lets frame 1 sit anywhere within the per-frame error of J_1
(a jump from the current body) and lets consecutive frames jitter; L_vel ties
P̂_1 to P_0 and the frames to each other.  It costs one more skinned frame
per sample.
"""
from __future__ import annotations

import torch
from torch.nn import functional as F

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, PosePrior, smplx_to_world
from demos_ros.core.body.skinning import SkinningTables, farthest_point_subset, full_rotations, skin
from demos_ros.core.constants import BODY_LATENT_DIM, NUM_BODY_JOINTS, NUM_HAND_JOINTS, NUM_HAND_PCA
from demos_ros.core.nets.config import LossConfig
from demos_ros.core.nets.goalnet import GoalOutput
from demos_ros.core.nets.inputs import NetInputs
from demos_ros.core.nets.posenet import PoseOutput

__all__ = ["PoseLoss", "goal_loss", "kl_divergence", "route_loss"]


def kl_divergence(mu: torch.Tensor, log_sigma: torch.Tensor) -> torch.Tensor:
    """KL(N(μ, σ²) || N(0, I)) = 0.5 (σ² + μ² - 1 - 2 log σ), averaged over batch and dimensions."""
    return 0.5 * ((2.0 * log_sigma).exp() + mu ** 2 - 1.0 - 2.0 * log_sigma).mean()


def _need(x: NetInputs, *names: str) -> None:
    missing = [n for n in names if getattr(x, n) is None]
    if missing:
        raise ValueError(f"the loss needs the recorded {', '.join(missing)}; the inputs have none "
                         "(convert a training batch with network_inputs)")


def goal_loss(out: GoalOutput, x: NetInputs, lambda1: float = 0.3) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """L_goal of a GoalNet training pass (``out.mu``/``log_sigma`` from the posterior)."""
    _need(x, "goal_t", "goal_r")
    terms = {"t": F.l1_loss(out.t, x.goal_t), "r": F.l1_loss(out.r, x.goal_r),
             "kl": kl_divergence(out.mu, out.log_sigma)}
    total = terms["t"] + terms["r"] + lambda1 * terms["kl"]
    return total, {k: v.detach() for k, v in terms.items()}


def route_loss(t_hat: torch.Tensor, r_hat: torch.Tensor, x: NetInputs) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """L_route of predicted ``t̂ (B, K, 3)``, ``r̂ (B, K, 6)`` against the recorded route."""
    _need(x, "route_t", "route_r")
    terms = {"t": F.l1_loss(t_hat, x.route_t), "r": F.l1_loss(r_hat, x.route_r)}
    return terms["t"] + terms["r"], {k: v.detach() for k, v in terms.items()}


class PoseLoss:
    """L_pose with its body-model terms; holds the frozen prior and the skinning tables.

    Not an ``nn.Module`` on purpose: ``.train()`` on a trainer's modules never
    switches the prior's dropout on.
    """

    def __init__(self, prior: PosePrior, tables: SkinningTables, hand_components: torch.Tensor,
                 lambdas: tuple[float, ...] = LossConfig().lambdas, velocity_weight: float = 0.0) -> None:
        if isinstance(prior, torch.nn.Module):
            prior.eval().requires_grad_(False)
        self.prior = prior
        self.tables = tables
        self.hand_components = hand_components.float()                     # (2, P, 45)
        self.lambdas = tuple(float(v) for v in lambdas)
        self.velocity_weight = float(velocity_weight)                      # λ_vel

    @classmethod
    def build(cls, body_model: BodyModel, prior: PosePrior, cfg: LossConfig = LossConfig()) -> "PoseLoss":
        """From a body model, the pose prior and a typed :class:`LossConfig` (the vertex subset)."""
        ids = None if cfg.vert_subset == 0 else farthest_point_subset(body_model, cfg.vert_subset)
        return cls(prior, SkinningTables.from_body_model(body_model, ids), body_model.hand_components, cfg.lambdas,
                   cfg.velocity_weight)

    def _body_rotations(self, theta_p: torch.Tensor) -> torch.Tensor:
        """(N, 32) -> (N, 21, 3, 3) through the prior's decoder."""
        if hasattr(self.prior, "decode_matrot"):
            return self.prior.decode_matrot(theta_p)
        aa = self.prior.decode(theta_p)
        aa = aa["pose_body"] if isinstance(aa, dict) else aa
        return rotations.axis_angle_to_matrix(aa.reshape(-1, NUM_BODY_JOINTS, 3))

    def body_points(self, pose: torch.Tensor, betas: torch.Tensor, t: torch.Tensor,
                    r6: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Joints (B, K, 55, 3) and subset vertices (B, K, S, 3) of poses ``P (B, K, 56)`` placed at
        ``t (B, K, 3)``, ``r6 (B, K, 6)`` with shape ``betas (B, 10)`` (same frame as t)."""
        B, K, _ = pose.shape
        N = B * K
        flat = pose.reshape(N, -1)                                                     # (N, 56)
        body = self._body_rotations(flat[:, :BODY_LATENT_DIM])                         # (N, 21, 3, 3)
        pca = flat[:, BODY_LATENT_DIM:].reshape(N, 2, NUM_HAND_PCA)                    # (N, 2, 12)
        hands = torch.einsum("nhp,hpk->nhk", pca, self.hand_components.to(pca.dtype))  # (N, 2, 45)
        rot = full_rotations(body, hands.reshape(N, 2, NUM_HAND_JOINTS, 3))           # (N, 55, 3, 3)
        b = betas[:, None].expand(B, K, betas.shape[-1]).reshape(N, -1)                # (N, 10)
        joints, verts = skin(self.tables, b, rot)                                      # SMPL-X frame
        R = rotations.rot6d_to_matrix(r6.reshape(N, 6))                                # (N, 3, 3)
        tt = t.reshape(N, 3)
        j0 = joints[:, 0]
        joints = smplx_to_world(joints, j0, R, tt)                                     # (N, 55, 3)
        verts = smplx_to_world(verts, j0, R, tt)                                       # (N, S, 3)
        return joints.reshape(B, K, *joints.shape[1:]), verts.reshape(B, K, *verts.shape[1:])

    def __call__(self, out: PoseOutput, x: NetInputs) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """L_pose of a PoseNet training pass against the recorded poses, states and phase steps."""
        _need(x, "pose", "route_t", "route_r", "state", "omega")
        l2, l3, l4, l5, l6, l7 = self.lambdas[1:]
        joints_hat, verts_hat = self.body_points(out.pose, x.betas, x.route_t, x.route_r)
        with torch.no_grad():
            joints, verts = self.body_points(x.pose, x.betas, x.route_t, x.route_r)
        terms = {
            "kl": kl_divergence(out.mu, out.log_sigma) if out.mu is not None else out.pose.new_zeros(()),
            "joint": F.l1_loss(joints_hat, joints),
            "vert": F.l1_loss(verts_hat, verts),
            "theta": F.l1_loss(out.pose, x.pose),
            "state": F.cross_entropy(out.state_logits.flatten(0, 1), x.state.flatten()),
            "phase": F.l1_loss(out.omega, x.omega),
        }
        total = (l2 * terms["kl"] + l3 * terms["joint"] + l4 * terms["vert"] + l5 * terms["theta"]
                 + l6 * terms["state"] + l7 * terms["phase"])
        if self.velocity_weight > 0:
            terms["vel"] = self.velocity_loss(joints_hat, joints, x)
            total = total + self.velocity_weight * terms["vel"]
        return total, {k: v.detach() for k, v in terms.items()}

    def velocity_loss(self, joints_hat: torch.Tensor, joints: torch.Tensor, x: NetInputs) -> torch.Tensor:
        """L_vel of predicted and recorded joints ``(B, K, 55, 3)`` (body frame), from J_0 of P_0 at the origin."""
        B = joints.shape[0]
        with torch.no_grad():
            j0, _ = self.body_points(x.start_pose[:, None], x.betas, x.r0.new_zeros(B, 1, 3), x.r0[:, None])
        seq_hat = torch.cat([j0, joints_hat], 1)                                       # (B, K+1, 55, 3)
        seq = torch.cat([j0, joints], 1)
        return F.l1_loss(seq_hat.diff(dim=1), seq.diff(dim=1))
