"""Upper-body posture: spine, head and arms as local rotations (body frame).

Arms hang from the T-pose by an abduction of ``ARM_DOWN`` about the forward
axis; shoulder flexion (arm forward) is then a rotation about the lateral
axis, elbow flexion a rotation that brings the forearm forward.  Angles in
radians, arrays of shape (T,).
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.procedural.skeleton import (
    HEAD, L_ELBOW, L_SHOULDER, NECK, R_ELBOW, R_SHOULDER, SPINE1, SPINE2, SPINE3, NB, rot_x, rot_y, rot_z,
)

#: rad, arm abduction from the T-pose to a relaxed hanging arm (a little away from the body)
ARM_DOWN = np.deg2rad(82.0)
#: share of the trunk flexion/rotation carried by spine1, spine2, spine3
SPINE_SHARE = (0.4, 0.35, 0.25)


def upper_body(T: int, shoulder_flex_l, shoulder_flex_r, elbow_l, elbow_r,
               trunk_pitch=0.0, trunk_yaw=0.0, head_pitch=0.0, arm_abduction=0.0, head_yaw=0.0) -> np.ndarray:
    """Local rotations (T, 22, 3, 3) of spine, neck, head and arms (legs identity).

    ``shoulder_flex_*``: arm forward (+) / back (-); ``elbow_*``: flexion (+);
    ``trunk_pitch``: forward flexion of the spine (+); ``trunk_yaw``: spine
    rotation to the left (+); ``head_pitch``: head down (+);
    ``arm_abduction``: extra abduction (+, arms away from the body);
    ``head_yaw``: neck rotation to the left (+) on top of the trunk's (a
    walker's head undoes the thorax's counter-rotation).  All broadcast to (T,).
    """
    b = lambda a: np.broadcast_to(np.asarray(a, dtype=np.float64), (T,))  # noqa: E731
    out = np.broadcast_to(np.eye(3), (T, NB, 3, 3)).copy()
    pitch, yaw = b(trunk_pitch), b(trunk_yaw)
    for j, share in zip((SPINE1, SPINE2, SPINE3), SPINE_SHARE):
        out[:, j] = rot_z(share * yaw) @ rot_y(share * pitch)
    # neck and head keep the gaze level: undo most of the trunk pitch
    out[:, NECK] = rot_z(b(head_yaw)) @ rot_y(-0.5 * pitch)
    out[:, HEAD] = rot_y(b(head_pitch) - 0.3 * pitch)
    down = ARM_DOWN - b(arm_abduction)
    out[:, L_SHOULDER] = rot_y(-b(shoulder_flex_l)) @ rot_x(-down)
    out[:, R_SHOULDER] = rot_y(-b(shoulder_flex_r)) @ rot_x(down)
    out[:, L_ELBOW] = rot_z(-b(elbow_l))
    out[:, R_ELBOW] = rot_z(b(elbow_r))
    return out
