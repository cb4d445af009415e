"""Rest skeleton of one body shape and numpy forward kinematics in the body frame.

The motion generator works in the **body frame** of the pelvis: x forward,
y left, z up (the world axes of a body with identity root orientation).
SMPL-X's canonical frame (x left, y up, z forward) maps onto it with
``R_BODY_FROM_SMPLX`` (= the body model's ``R_WORLD_FROM_SMPLX``); a joint's
local rotation converts as ``R_smplx = M^T R_body M``.

In this frame: knee flexion is a positive rotation about +y (the shin swings
back), hip flexion a negative one (the thigh swings forward), ankle
plantarflexion a positive one (the toes go down).

:class:`Skeleton` holds what the generator needs about one shape ``betas``:
rest joints relative to the pelvis, thigh/shin lengths, the ankle height
above the sole, heel and toe pivot points of the foot, the lowest gluteus
point below the hip line -- all measured on the body model's rest mesh.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from demos_ros.core.body import joints as JT
from demos_ros.core.body.model import R_WORLD_FROM_SMPLX, BodyModel

M = R_WORLD_FROM_SMPLX          # body <- smplx
NB = 1 + JT.NUM_BODY_JOINTS     # 22 joints driven by the generator (pelvis + body pose)
PARENTS = np.asarray(JT.PARENTS[:NB])
#: m, the toe rocker's pivot on the sole ahead of the toe (ball) joint.  The sole vertices
#: between the joint and the toes' skinning rotate with the foot: about the point under the
#: joint, a 68 deg toe-off pushed them 1.1 cm through the floor in the frame before lift-off
TOE_PIVOT_AHEAD = 0.015

# joint indices used by the generator
PELVIS, L_HIP, R_HIP, SPINE1, L_KNEE, R_KNEE, SPINE2, L_ANKLE, R_ANKLE, SPINE3, \
    L_FOOT, R_FOOT, NECK, L_COLLAR, R_COLLAR, HEAD, L_SHOULDER, R_SHOULDER, \
    L_ELBOW, R_ELBOW, L_WRIST, R_WRIST = range(NB)
HIPS, KNEES, ANKLES, TOES = (L_HIP, R_HIP), (L_KNEE, R_KNEE), (L_ANKLE, R_ANKLE), (L_FOOT, R_FOOT)


def smplx_to_body_rot(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) smplx-frame rotations -> body frame ``M R M^T``."""
    return M @ R @ M.T


def body_to_smplx_rot(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) body-frame rotations -> smplx frame ``M^T R M``."""
    return M.T @ R @ M


def rot_x(a: np.ndarray) -> np.ndarray:
    """(...,) angles -> (..., 3, 3) rotations about x."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a: np.ndarray) -> np.ndarray:
    """(...,) angles -> (..., 3, 3) rotations about y."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a: np.ndarray) -> np.ndarray:
    """(...,) angles -> (..., 3, 3) rotations about z."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def forward_kinematics(rest: np.ndarray, R_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame FK of the 22 driven joints.

    ``rest (22, 3)`` rest joints relative to the pelvis, ``R_local (T, 22, 3, 3)``
    local rotations (pelvis entry ignored: the pelvis is the frame) ->
    ``(G (T, 22, 3, 3) global rotations, p (T, 22, 3) positions)`` in the
    pelvis frame.
    """
    T = R_local.shape[0]
    G = np.empty((T, NB, 3, 3))
    p = np.empty((T, NB, 3))
    G[:, 0] = np.eye(3)
    p[:, 0] = rest[0]
    for j in range(1, NB):
        q = PARENTS[j]
        G[:, j] = G[:, q] @ R_local[:, j]
        p[:, j] = p[:, q] + np.einsum("tij,j->ti", G[:, q], rest[j] - rest[q])
    return G, p


@dataclass(frozen=True)
class Skeleton:
    """Rest geometry of one shape in the body frame (pelvis at the origin)."""

    betas: np.ndarray          # (10,)
    rest: np.ndarray           # (22, 3) rest joints relative to the pelvis
    pelvis_height: float       # m, pelvis above the sole of the rest body
    ankle_height: float        # m, ankle above the sole
    heel: np.ndarray           # (3,) heel pivot relative to the ankle (on the sole), foot frame
    toe: np.ndarray            # (3,) toe pivot (on the sole, TOE_PIVOT_AHEAD ahead of the toe joint) relative to the ankle
    toe_tip: np.ndarray        # (3,) front end of the toes (on the sole) relative to the ankle
    gluteus_drop: float        # m, lowest gluteus vertex below the pelvis joint (rest)
    gluteus_back: float        # m, rearmost gluteus vertex behind the pelvis joint (rest)
    back_depth: float          # m, rearmost back vertex behind the pelvis joint (rest)

    @property
    def thigh(self) -> np.ndarray:
        """(2,) hip-knee lengths (left, right)."""
        return np.linalg.norm(self.rest[list(KNEES)] - self.rest[list(HIPS)], axis=1)

    @property
    def shin(self) -> np.ndarray:
        """(2,) knee-ankle lengths (left, right)."""
        return np.linalg.norm(self.rest[list(ANKLES)] - self.rest[list(KNEES)], axis=1)

    @property
    def leg_length(self) -> float:
        return float((self.thigh + self.shin).mean())

    @classmethod
    def from_model(cls, model: BodyModel, betas: np.ndarray, parts: dict) -> "Skeleton":
        """Measure a shape on the body model's rest mesh (one forward pass)."""
        b = torch.as_tensor(np.asarray(betas, np.float64).reshape(1, -1), dtype=torch.float32)
        with torch.no_grad():
            out = model.forward_smplx(b, torch.zeros(1, JT.NUM_BODY_JOINTS * 3),
                                      torch.zeros(1, 2, JT.NUM_HAND_JOINTS * 3))
        j = out.joints[0, :NB].numpy().astype(np.float64)            # (22, 3) smplx frame
        v = out.vertices[0].numpy().astype(np.float64)                # (V, 3)
        rest = (j - j[0]) @ M.T                                       # (22, 3) body frame
        vb = (v - j[0]) @ M.T                                         # (V, 3) body frame
        sole = vb[:, 2].min()
        foot = vb[parts["left_foot"]]
        ankle = rest[L_ANKLE]
        heel_x = foot[:, 0].min() + 0.015
        toe_x = rest[L_FOOT, 0] + TOE_PIVOT_AHEAD
        tip_x = foot[:, 0].max()
        rel = lambda x: np.array([x - ankle[0], 0.0, sole - ankle[2]])  # noqa: E731
        glute = vb[parts["gluteus"]]
        back = vb[parts["back"]]
        return cls(betas=np.asarray(betas, np.float64).reshape(-1), rest=rest,
                   pelvis_height=float(-sole), ankle_height=float(ankle[2] - sole),
                   heel=rel(heel_x), toe=rel(toe_x), toe_tip=rel(tip_x),
                   gluteus_drop=float(-glute[:, 2].min()), gluteus_back=float(-glute[:, 0].min()),
                   back_depth=float(-back[:, 0].min()))
