"""The motion record: per-frame SMPL-X parameters and ground-truth labels.

``MotionRecord`` is what the generator returns and the dataset step stores:
``t (T, 3)`` world pelvis position, ``R (T, 3, 3)`` world root orientation
(:attr:`r6d` gives the paper's 6-D form), ``betas (10,)``, ``body_pose
(T, 21, 3)`` SMPL-X axis-angle, ``hand_pose (T, 2, 12)`` hand PCA
coefficients, ``states (T,)`` :class:`AnchorState`, ``phase (T,)``, plus
the planned anchor contacts.  Joints and vertices are computed on demand by
:meth:`forward` (batched body-model passes, ``chunk`` frames each).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, BodyParams


@dataclass
class MotionRecord:
    """T frames of one body (see the module docstring)."""

    fps: float
    betas: np.ndarray        # (10,)
    t: np.ndarray            # (T, 3) world pelvis position, m
    R: np.ndarray            # (T, 3, 3) world root orientation
    body_pose: np.ndarray    # (T, 21, 3) SMPL-X axis-angle (joints 1..21)
    hand_pose: np.ndarray    # (T, 2, 12) hand PCA (left, right)
    states: np.ndarray       # (T,) int8 AnchorState
    phase: np.ndarray        # (T,) float32 in [0, 1), 0 outside locomotion
    contact: np.ndarray      # (T, 4) bool planned anchors: left foot, right foot, gluteus, back
    knee: np.ndarray         # (T, 2) rad knee flexion (left, right)
    scene_id: str = ""
    seed: int = 0
    segments: list = field(default_factory=list)  # [(name, first frame, frame count)]

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def r6d(self) -> np.ndarray:
        """(T, 6) 6-D root orientation (first two columns of R)."""
        return rotations.matrix_to_rot6d(self.R)

    def params(self, start: int = 0, stop: int | None = None) -> BodyParams:
        """Body-model parameters of frames ``start:stop``."""
        sl = slice(start, stop)
        T = len(self.t[sl])
        return BodyParams(t=self.t[sl], r=self.R[sl], betas=np.repeat(self.betas[None], T, axis=0),
                          body_pose=self.body_pose[sl], hand_pose=self.hand_pose[sl])

    def forward(self, model: BodyModel, chunk: int = 120, vertices: bool = True,
                frames: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """World ``joints (T, 55, 3)`` and ``vertices (T, V, 3)`` (float32), batched.

        ``frames`` (optional int array) restricts the pass to those frames.
        """
        idx = np.arange(len(self)) if frames is None else np.asarray(frames, dtype=np.int64)
        J, V = [], []
        with torch.no_grad():
            for a in range(0, len(idx), chunk):
                sel = idx[a:a + chunk]
                B = len(sel)
                p = BodyParams(t=self.t[sel], r=self.R[sel], betas=np.repeat(self.betas[None], B, axis=0),
                               body_pose=self.body_pose[sel], hand_pose=self.hand_pose[sel])
                out = model.forward(p)
                J.append(out.joints.numpy())
                if vertices:
                    V.append(out.vertices.numpy())
        res = {"joints": np.concatenate(J) if J else np.zeros((0, 55, 3), np.float32)}
        if vertices:
            res["vertices"] = np.concatenate(V) if V else np.zeros((0, model.num_vertices, 3), np.float32)
        return res
