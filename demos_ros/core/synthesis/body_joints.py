"""SMPL-X joints and decoded poses of execution frames (no vertices: what no-skating and the messages need).

    bj = BodyJoints.build(body_model, prior)
    joints = bj.joints(t (B, 3), r6 (B, 6), betas (B, 10), pose (B, 56))    # (B, 55, 3) world, m
    joints, body_pose = bj.joints_and_pose(t, r6, betas, pose)              # and the (B, 21, 3) axis-angle pose

θp is decoded by the pose prior (its rotation matrices), θh through the body
model's hand PCA, and the joints come from the exact skinning of
:mod:`demos_ros.core.body.skinning` with no vertex (the rest joints are linear
in β), equal to the body model's joints within 1e-6 m: 1.36 ms for B = 1
on one thread with the other core busy (median of 200; 1.78 ms with the kinematic chain one
joint at a time instead of one batched product per tree depth).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, PosePrior, smplx_to_world
from demos_ros.core.body.skinning import SkinningTables, full_rotations, skin
from demos_ros.core.constants import BODY_LATENT_DIM, NUM_BODY_JOINTS, NUM_HAND_JOINTS, NUM_HAND_PCA

__all__ = ["BodyJoints"]


@dataclass(frozen=True)
class BodyJoints:
    """The prior, the hand PCA and the joint tables of one body model."""

    prior: PosePrior
    tables: SkinningTables              # one vertex (skinning needs a subset; the joints are exact)
    hand_components: torch.Tensor       # (2, P, 45)

    @classmethod
    def build(cls, body_model: BodyModel, prior: PosePrior) -> "BodyJoints":
        return cls(prior, SkinningTables.from_body_model(body_model, np.array([0])),
                   body_model.hand_components.float())

    @torch.no_grad()
    def rotations(self, pose: np.ndarray) -> torch.Tensor:
        """(B, 55, 3, 3) joint rotations of ``pose (B, 56)`` = θp ⊕ θh (identity root and face)."""
        P = torch.as_tensor(np.asarray(pose), dtype=torch.float32)
        B = P.shape[0]
        body = self.prior.decode_matrot(P[:, :BODY_LATENT_DIM])                              # (B, 21, 3, 3)
        pca = P[:, BODY_LATENT_DIM:].reshape(B, 2, NUM_HAND_PCA)                              # (B, 2, 12)
        hands = torch.einsum("bhp,hpk->bhk", pca, self.hand_components)                        # (B, 2, 45)
        return full_rotations(body, hands.reshape(B, 2, NUM_HAND_JOINTS, 3))

    @torch.no_grad()
    def joints(self, t: np.ndarray, r6: np.ndarray, betas: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """(B, 55, 3) world joints of bodies at pelvis ``t (B, 3)``, orientation ``r6 (B, 6)``."""
        return self.joints_and_pose(t, r6, betas, pose)[0]

    @torch.no_grad()
    def joints_and_pose(self, t: np.ndarray, r6: np.ndarray, betas: np.ndarray, pose: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """World joints (B, 55, 3) and the axis-angle body pose (B, 21, 3) decoded from θp of
        ``pose (B, 56)``, from one pass of the prior's decoder."""
        rot = self.rotations(pose)                                                            # (B, 55, 3, 3)
        b = torch.as_tensor(np.asarray(betas), dtype=torch.float32)
        J, _ = skin(self.tables, b, rot)                                                      # (B, 55, 3) SMPL-X frame
        R = rotations.rot6d_to_matrix(torch.as_tensor(np.asarray(r6), dtype=torch.float32))  # (B, 3, 3)
        world = smplx_to_world(J, J[:, 0], R, torch.as_tensor(np.asarray(t), dtype=torch.float32))
        body_pose = rotations.matrix_to_axis_angle(rot[:, 1:1 + NUM_BODY_JOINTS])             # (B, 21, 3)
        return world.numpy().astype(np.float64), body_pose.numpy()
