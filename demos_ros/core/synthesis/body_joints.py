"""SMPL-X joints and decoded poses of execution frames (no vertices: what no-skating and the messages need).

    bj = BodyJoints.build(body_model, prior)
    joints = bj.joints(t (B, 3), r6 (B, 6), betas (B, 10), pose (B, 56))    # (B, 55, 3) world, m
    joints, body_pose = bj.joints_and_pose(t, r6, betas, pose)              # and the (B, 21, 3) axis-angle pose

θp is decoded by the pose prior (its rotation matrices), θh through the body
model's hand PCA, and the joints come from the kinematic chain of the body model's
joint tables (the rest joints are linear in β; compiled, float64:
:mod:`demos_ros.core.body.chain_kernels`), equal to the exact skinning of
:mod:`demos_ros.core.body.skinning` within float32 rounding.  :meth:`rotations` gives the
torch rotations for the vertex skinning of the messages and markers.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.body import chain_kernels
from demos_ros.core.body.model import R_WORLD_FROM_SMPLX, BodyModel, PosePrior
from demos_ros.core.body.skinning import SkinningTables, full_rotations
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
        chain_kernels.warm_up()                                  # compiled (or loaded) before the first tick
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
        ``pose (B, 56)``, from one pass of the prior's decoder; the chain itself compiled
        (:func:`~demos_ros.core.body.chain_kernels.posed_joints`, float64)."""
        P = np.asarray(pose, np.float64)
        B = P.shape[0]
        body = self.prior.decode_matrot(torch.as_tensor(P[:, :BODY_LATENT_DIM], dtype=torch.float32))  # (B, 21, 3, 3)
        hands = np.einsum("bhp,hpk->bhk", P[:, BODY_LATENT_DIM:].reshape(B, 2, NUM_HAND_PCA), self._hand_pca)
        rest = self._rest_joints(np.asarray(betas, np.float64))                                 # (B, 55, 3)
        A = np.asarray(rotations.rot6d_to_matrix(np.asarray(r6, np.float64))) @ R_WORLD_FROM_SMPLX   # (B, 3, 3)
        world, body_pose = chain_kernels.posed_joints(body.numpy().astype(np.float64), hands.reshape(B, 2 * NUM_HAND_JOINTS, 3),
                                                      rest, self._parents, A, np.asarray(t, np.float64))
        return world, body_pose.astype(np.float32)

    @cached_property
    def _hand_pca(self) -> np.ndarray:
        return self.hand_components.double().numpy()                                         # (2, P, 45)

    @cached_property
    def _parents(self) -> np.ndarray:
        return self.tables.parents.numpy().astype(np.int64)

    @cached_property
    def _joint_shape(self) -> tuple[np.ndarray, np.ndarray]:
        return self.tables.J_template.double().numpy(), self.tables.J_shapedirs.double().numpy()

    def _rest_joints(self, betas: np.ndarray) -> np.ndarray:
        """(B, 55, 3) rest joints of shapes ``betas (B, >= NB)`` (linear in β), SMPL-X frame."""
        J0, dirs = self._joint_shape
        return J0 + np.einsum("jcb,nb->njc", dirs, betas[:, :dirs.shape[-1]])
