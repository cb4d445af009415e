"""A motion before leg IK: pelvis, foot targets, upper-body rotations, labels.

Every activity (idle, walk, sit, lie) builds a :class:`Track` of T frames;
tracks are concatenated in time and :func:`demos_ros.core.procedural.pose.solve_track`
turns them into SMPL-X parameters.  The world is REP-103 (z up); rotations
of joints are local, in the body frame of :mod:`demos_ros.core.procedural.skeleton`.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from demos_ros.core.procedural.skeleton import NB


@dataclass
class Track:
    """T frames; see the module docstring."""

    t: np.ndarray          # (T, 3) world pelvis position
    R: np.ndarray          # (T, 3, 3) world pelvis orientation
    ankle: np.ndarray      # (T, 2, 3) world ankle targets (left, right)
    foot_R: np.ndarray     # (T, 2, 3, 3) world foot orientations
    toe: np.ndarray        # (T, 2) toe-joint pitch (rad, negative = toes bent up)
    pole: np.ndarray       # (T, 2, 3) world direction the knees point to
    local: np.ndarray      # (T, 22, 3, 3) local rotations of the non-leg joints (legs ignored
                           # where ik_weight = 1)
    ik_weight: np.ndarray  # (T,) 1 = legs from IK, 0 = legs from ``local``; blended in between
    states: np.ndarray     # (T,) int8 ground-truth AnchorState
    phase: np.ndarray      # (T,) float32 ground-truth locomotion phase in [0, 1)
    contact: np.ndarray    # (T, 4) bool planned anchors: left foot, right foot, gluteus, back

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @staticmethod
    def concat(tracks: list["Track"]) -> "Track":
        return Track(**{f.name: np.concatenate([getattr(tr, f.name) for tr in tracks], axis=0)
                        for f in fields(Track)})

    @staticmethod
    def empty_local(T: int) -> np.ndarray:
        """(T, 22, 3, 3) identities."""
        return np.broadcast_to(np.eye(3), (T, NB, 3, 3)).copy()
