"""Differentiable SMPL-X skinning of a vertex subset (joints exact, chosen vertices exact).

``smplx``'s forward always skins all 10 475 vertices.  A loss that needs the
joints and only some vertices (PoseNet's L_joint and L_vert) can skin just
those: the joints come from the shaped rest joints, which are linear in β
(``J = J_regressor (v_template + shapedirs β)`` is precomputed as
``J_template + J_shapedirs β``), and linear blend skinning of a vertex only
reads that vertex's row of the template, shape and pose blend shapes and
skinning weights.  :class:`SkinningTables` holds those rows (taken once from
a :class:`~demos_ros.core.body.model.BodyModel`'s smplx layer), :func:`skin`
is the stateless pass (the same arithmetic as ``smplx.lbs.lbs``)::

    tables = SkinningTables.from_body_model(bm, farthest_point_subset(bm, 512))
    joints, verts = skin(tables, betas (N, 10), rot_mats (N, 55, 3, 3))   # SMPL-X frame, y up

Map the result to the world with :func:`demos_ros.core.body.model.smplx_to_world`
(``joints[:, 0]`` is the pelvis).  ``full_rotations`` assembles the 55
rotations from the body, hand and (zero) face poses.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.constants import NUM_FACE_JOINTS, NUM_HAND_JOINTS, NUM_JOINTS

from .model import BodyModel

__all__ = ["SkinningTables", "farthest_point_subset", "full_rotations", "skin"]


@dataclass(frozen=True)
class SkinningTables:
    """The rows of one body model's skinning tensors for S chosen vertices."""

    vertex_ids: torch.Tensor     # (S,) int64 vertex indices
    v_template: torch.Tensor     # (S, 3) rest vertices, SMPL-X frame
    shapedirs: torch.Tensor      # (S, 3, NB) shape blend shapes
    posedirs: torch.Tensor       # (P, S*3) pose blend shapes (P = 54*9)
    weights: torch.Tensor        # (S, 55) skinning weights
    J_template: torch.Tensor     # (55, 3) rest joints of the mean shape
    J_shapedirs: torch.Tensor    # (55, 3, NB) joints' shape directions
    parents: torch.Tensor        # (55,) int64 kinematic tree

    @classmethod
    def from_body_model(cls, bm: BodyModel, vertex_ids: Optional[np.ndarray] = None) -> "SkinningTables":
        """Tables of ``bm`` for ``vertex_ids`` (None: every vertex)."""
        layer = bm.layer(1)
        V = int(layer.v_template.shape[0])
        ids = torch.arange(V) if vertex_ids is None else torch.as_tensor(np.asarray(vertex_ids), dtype=torch.int64)
        if ids.numel() == 0 or int(ids.min()) < 0 or int(ids.max()) >= V:
            raise ValueError(f"SkinningTables: vertex ids must be a non-empty subset of 0..{V - 1}")
        vt = layer.v_template.detach().float()                                   # (V, 3)
        sd = layer.shapedirs.detach().float()                                    # (V, 3, NB)
        Jr = layer.J_regressor.detach().float()                                  # (55, V)
        P = layer.posedirs.shape[0]
        pd = layer.posedirs.detach().float().reshape(P, V, 3)[:, ids].reshape(P, -1)   # (P, S*3)
        return cls(ids, vt[ids], sd[ids], pd, layer.lbs_weights.detach().float()[ids],
                   Jr @ vt, torch.einsum("jv,vcb->jcb", Jr, sd), layer.parents.detach().long())


def farthest_point_subset(bm: BodyModel, count: int, start: int = 0) -> np.ndarray:
    """(count,) int64 ids of rest-mesh vertices spread evenly over the body (farthest-point sampling
    from vertex ``start``; deterministic).  ``count`` >= the vertex count gives every vertex."""
    v, _ = bm.rest_template()                                                    # (V, 3)
    V = len(v)
    if count >= V:
        return np.arange(V, dtype=np.int64)
    ids = np.empty(count, np.int64)
    d = np.full(V, np.inf)
    ids[0] = start
    for i in range(1, count):
        d = np.minimum(d, ((v - v[ids[i - 1]]) ** 2).sum(1))
        ids[i] = int(np.argmax(d))
    return np.sort(ids)


def full_rotations(body: torch.Tensor, hands_aa: torch.Tensor) -> torch.Tensor:
    """(N, 55, 3, 3) SMPL-X joint rotations: identity root and face, ``body (N, 21, 3, 3)`` rotation
    matrices, ``hands_aa (N, 2, 15, 3)`` axis-angle (left, right)."""
    N = body.shape[0]
    eye = torch.eye(3, dtype=body.dtype, device=body.device).expand(N, 1, 3, 3)
    hands = rotations.axis_angle_to_matrix(hands_aa.reshape(N, 2 * NUM_HAND_JOINTS, 3))   # (N, 30, 3, 3)
    return torch.cat([eye, body, eye.expand(N, NUM_FACE_JOINTS, 3, 3), hands], 1)


@functools.lru_cache(maxsize=8)
def _tree_levels(parents: tuple) -> tuple[list, torch.Tensor]:
    """The kinematic tree ``parents`` (parent index per joint, -1 at the root) by depth: for each
    depth d >= 1, the joints at d and their parents' positions among the joints at d - 1; and
    each joint's position in the depth-ordered concatenation."""
    depth = [0] * len(parents)
    for j in range(1, len(parents)):
        depth[j] = depth[parents[j]] + 1
    by_depth = [[j for j in range(len(parents)) if depth[j] == d] for d in range(max(depth) + 1)]
    levels, position = [], {}
    for d, ids in enumerate(by_depth):
        if d:
            prev = {j: k for k, j in enumerate(by_depth[d - 1])}
            levels.append((torch.tensor(ids), torch.tensor([prev[parents[j]] for j in ids])))
        for j in ids:
            position[j] = len(position)
    return levels, torch.tensor([position[j] for j in range(len(parents))])


def _rigid_transforms(rot: torch.Tensor, J: torch.Tensor, parents: torch.Tensor):
    """Posed joints (N, 55, 3) and relative transforms (N, 55, 4, 4) along the kinematic tree,
    one batched product per tree depth (10 for SMPL-X, instead of 54 one joint at a time)."""
    N = rot.shape[0]
    rel = J.clone()
    rel[:, 1:] = J[:, 1:] - J[:, parents[1:]]                                     # (N, 55, 3) bone offsets
    T = torch.cat([torch.cat([rot, rel[..., None]], -1),
                   torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=rot.dtype).expand(N, NUM_JOINTS, 1, 4)], -2)
    levels, order = _tree_levels(tuple(parents.tolist()))                      # cached per tree (0.6 µs key)
    chain = [T[:, :1]]                                                            # depth 0: the root
    for ids, parent_pos in levels:                                                # one batched matmul per depth
        chain.append(chain[-1][:, parent_pos] @ T[:, ids])
    G = torch.cat(chain, 1)[:, order]                                             # (N, 55, 4, 4) world-of-joint
    posed = G[..., :3, 3]                                                         # (N, 55, 3)
    A = G.clone()
    A[..., :3, 3] = G[..., :3, 3] - (G[..., :3, :3] @ J[..., None])[..., 0]       # remove the rest position
    return posed, A


def skin(tables: SkinningTables, betas: torch.Tensor, rot: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Joints (N, 55, 3) and the chosen vertices (N, S, 3), SMPL-X frame, zero root translation.

    ``betas (N, NB)``; ``rot (N, 55, 3, 3)`` joint rotations (:func:`full_rotations`).
    Differentiable in both; equals ``smplx`` at those vertices.
    """
    N = rot.shape[0]
    NB = tables.shapedirs.shape[-1]
    b = betas[:, :NB]
    J = tables.J_template + torch.einsum("jcb,nb->njc", tables.J_shapedirs, b)    # (N, 55, 3) rest joints
    v = tables.v_template + torch.einsum("scb,nb->nsc", tables.shapedirs, b)      # (N, S, 3) shaped
    eye = torch.eye(3, dtype=rot.dtype)
    pose_feature = (rot[:, 1:] - eye).reshape(N, -1)                              # (N, 486)
    v = v + (pose_feature @ tables.posedirs).reshape(N, -1, 3)                    # (N, S, 3) pose correctives
    posed, A = _rigid_transforms(rot, J, tables.parents)
    T = torch.einsum("sj,njab->nsab", tables.weights, A[..., :3, :])              # (N, S, 3, 4) blended
    verts = (T[..., :3] @ v[..., None])[..., 0] + T[..., 3]                       # (N, S, 3)
    return posed, verts
