"""Track -> local joint rotations (leg IK) -> SMPL-X body parameters."""
from __future__ import annotations

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.procedural.ik import leg_ik
from demos_ros.core.procedural.skeleton import (
    ANKLES, HIPS, KNEES, NB, TOES, Skeleton, body_to_smplx_rot, rot_y,
)
from demos_ros.core.procedural.track import Track

LEG_JOINTS = HIPS + KNEES + ANKLES + TOES


def slerp(Ra: np.ndarray, Rb: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Rotation interpolation (..., 3, 3) from Ra (w = 0) to Rb (w = 1); w (...,)."""
    qa = rotations.matrix_to_quaternion(Ra)
    qb = rotations.matrix_to_quaternion(Rb)
    dot = np.sum(qa * qb, -1, keepdims=True)
    qb = np.where(dot < 0, -qb, qb)
    dot = np.abs(dot).clip(-1.0, 1.0)
    th = np.arccos(dot)
    w = np.asarray(w, dtype=np.float64)[..., None]
    s = np.sin(th)
    small = s < 1e-6
    s = np.where(small, 1.0, s)
    ca = np.where(small, 1.0 - w, np.sin((1.0 - w) * th) / s)
    cb = np.where(small, w, np.sin(w * th) / s)
    return rotations.quaternion_to_matrix(ca * qa + cb * qb)


def solve_track(track: Track, sk: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (T, 22, 3, 3) of the body frame and the knee angles (T, 2).

    Legs come from :func:`leg_ik` where ``ik_weight`` is 1, from
    ``track.local`` where it is 0 and are slerped in between.
    """
    T = len(track)
    Rt = np.swapaxes(track.R, -1, -2)                                 # (T, 3, 3) world -> pelvis
    local = track.local.copy()
    knees = np.zeros((T, 2))
    ik = track.ik_weight > 0
    if ik.any():
        idx = np.flatnonzero(ik)
        for side in (0, 1):
            tgt = np.einsum("tij,tj->ti", Rt[idx], track.ankle[idx, side] - track.t[idx])
            pole = np.einsum("tij,tj->ti", Rt[idx], track.pole[idx, side])
            foot = Rt[idx] @ track.foot_R[idx, side]
            Rh, Rk, Ra, k = leg_ik(sk.rest[HIPS[side]], sk.rest[KNEES[side]], sk.rest[ANKLES[side]],
                                   tgt, pole, foot)
            Rtoe = rot_y(track.toe[idx, side])
            w = track.ik_weight[idx]
            part = w < 1.0
            for j, R_ik in ((HIPS[side], Rh), (KNEES[side], Rk), (ANKLES[side], Ra), (TOES[side], Rtoe)):
                blended = R_ik.copy()
                if part.any():
                    blended[part] = slerp(local[idx[part], j], R_ik[part], w[part])
                local[idx, j] = blended
            knees[idx, side] = k
    return local, knees


def to_smplx_body_pose(local: np.ndarray) -> np.ndarray:
    """(T, 22, 3, 3) body-frame local rotations -> (T, 21, 3) SMPL-X axis-angle body pose."""
    return rotations.matrix_to_axis_angle(body_to_smplx_rot(local[:, 1:NB]))
