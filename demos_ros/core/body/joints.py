"""SMPL-X kinematic tree: the 55 joint names, their parents and derived counts.

The table is SMPL-X's own (it matches ``smplx.joint_names.JOINT_NAMES[:55]``
and the ``kintree_table`` of the real model files), so joint indices mean the
same thing for the procedural stand-in model and for real SMPL-X files.

Joint order: root (pelvis), 21 body joints, jaw, two eyes, 15 left-hand
joints, 15 right-hand joints.  The hand joints come per finger in the order
index, middle, pinky, ring, thumb (SMPL-X's order: pinky before ring), three
joints per finger from the knuckle outwards.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.constants import (  # noqa: F401  (re-exported joint counts)
    JOINTS_PER_FINGER,
    NUM_BODY_JOINTS,
    NUM_FACE_JOINTS,
    NUM_FINGERS,
    NUM_HAND_JOINTS,
    NUM_JOINTS,
    NUM_POSE_JOINTS,
    POSEDIRS_DIM,
)

ROOT = 0
JAW = 1 + NUM_BODY_JOINTS                    # 22
LEFT_EYE = JAW + 1                           # 23
RIGHT_EYE = JAW + 2                          # 24
LEFT_HAND_START = 1 + NUM_BODY_JOINTS + NUM_FACE_JOINTS   # 25
RIGHT_HAND_START = LEFT_HAND_START + NUM_HAND_JOINTS      # 40
BODY_POSE_SLICE = slice(1, 1 + NUM_BODY_JOINTS)           # joints 1..21

FINGER_NAMES = ("index", "middle", "pinky", "ring", "thumb")

BODY_JOINT_NAMES = (
    "pelvis",
    "left_hip", "right_hip", "spine1",
    "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3",
    "left_foot", "right_foot", "neck",
    "left_collar", "right_collar", "head",
    "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)
FACE_JOINT_NAMES = ("jaw", "left_eye_smplhf", "right_eye_smplhf")


def _hand_names(side: str) -> tuple[str, ...]:
    return tuple(f"{side}_{finger}{k}" for finger in FINGER_NAMES
                 for k in range(1, JOINTS_PER_FINGER + 1))


JOINT_NAMES: tuple[str, ...] = (
    BODY_JOINT_NAMES + FACE_JOINT_NAMES + _hand_names("left") + _hand_names("right")
)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}


def _parents() -> tuple[int, ...]:
    body = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
    face = (15, 15, 15)   # jaw and eyes hang from the head
    hands: list[int] = []
    for wrist, start in ((20, LEFT_HAND_START), (21, RIGHT_HAND_START)):
        for f in range(NUM_FINGERS):
            first = start + f * JOINTS_PER_FINGER
            hands += [wrist, first, first + 1]
    return body + face + tuple(hands)


#: Parent index of every joint (-1 for the root), SMPL-X's kinematic tree.
PARENTS: tuple[int, ...] = _parents()

#: Index of the mirror joint (left <-> right); central joints map to themselves.
MIRROR: tuple[int, ...] = tuple(
    JOINT_INDEX[n.replace("left", "@").replace("right", "left").replace("@", "right")]
    for n in JOINT_NAMES
)


def kintree_table() -> np.ndarray:
    """(2, 55) int64 table as stored in SMPL-X files: row 0 parents, row 1 ids.

    Real files store the root's parent as 2**32 - 1; smplx overwrites it with
    -1 on load, and so does this table.
    """
    return np.stack([np.asarray(PARENTS, dtype=np.int64),
                     np.arange(NUM_JOINTS, dtype=np.int64)])


def children(j: int) -> tuple[int, ...]:
    """Indices of the joints whose parent is ``j``."""
    return tuple(i for i, p in enumerate(PARENTS) if p == j)


def chain_to_root(j: int) -> tuple[int, ...]:
    """``(j, parent(j), ..., 0)``."""
    out = [j]
    while PARENTS[out[-1]] >= 0:
        out.append(PARENTS[out[-1]])
    return tuple(out)
