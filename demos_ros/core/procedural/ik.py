"""Analytic two-link leg IK in the pelvis (body) frame, vectorised over frames.

Given the hip (fixed in the pelvis frame), an ankle target, the direction the
knee should point and the desired global foot orientation, return the local
rotations of hip, knee and ankle.  The knee bends about its own +y axis
(flexion, see :mod:`demos_ros.core.procedural.skeleton`); the reach is limited
so that the hip-knee and knee-ankle lines never come closer than ``min_knee``
to a straight line (the caller keeps the targets reachable by lowering the
pelvis, so the limit is a safety net).

Two knee angles appear here: the *flexion* ``k`` is the rotation of the knee
joint from the rest pose (about +y), the *line angle* is the geometric angle
between the hip->knee and knee->ankle lines (0 = straight leg), as gait
analysis measures it.  A rest pose whose shank is not in line with its thigh
has a line angle of a few degrees at ``k = 0``.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.procedural.skeleton import rot_y


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def knee_angle_for_distance(u1: np.ndarray, u2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Knee flexion (T,) that puts the ankle at distance ``d (T,)`` from the hip.

    ``u1 (3,)`` hip->knee and ``u2 (3,)`` knee->ankle rest vectors; solves
    ``|u1 + Ry(k) u2| = d`` on the flexing branch.
    """
    A = u1[0] * u2[0] + u1[2] * u2[2]
    B = u1[0] * u2[2] - u1[2] * u2[0]
    C = u1[1] * u2[1]
    e = 0.5 * (d * d - u1 @ u1 - u2 @ u2) - C
    Rm = np.hypot(A, B)
    phi0 = np.arctan2(B, A)
    return phi0 + np.arccos(np.clip(e / Rm, -1.0, 1.0))


def distance_for_knee_angle(u1: np.ndarray, u2: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Hip-ankle distance (T,) at knee flexion ``k (T,)`` (inverse of the above)."""
    v = u1 + np.einsum("tij,j->ti", rot_y(k), u2)
    return np.linalg.norm(v, axis=-1)


def distance_for_line_angle(u1: np.ndarray, u2: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Hip-ankle distance (T,) at knee line angle ``g (T,)`` (rad, 0 = straight leg)."""
    a, b = np.linalg.norm(u1), np.linalg.norm(u2)
    return np.sqrt(a * a + b * b + 2.0 * a * b * np.cos(g))


def leg_ik(hip: np.ndarray, knee_rest: np.ndarray, ankle_rest: np.ndarray, target: np.ndarray,
           pole: np.ndarray, foot_R: np.ndarray, min_knee: float = np.deg2rad(1.0)):
    """Two-link IK of one leg over T frames (pelvis frame).

    ``hip, knee_rest, ankle_rest (3,)`` rest joints; ``target (T, 3)`` ankle
    target; ``pole (T, 3)`` direction the knee points to (forward);
    ``foot_R (T, 3, 3)`` desired global foot orientation; ``min_knee`` the
    smallest knee line angle (rad).  Returns local
    rotations ``(R_hip, R_knee, R_ankle)`` each (T, 3, 3) and the knee
    angle (T,).
    """
    u1 = knee_rest - hip
    u2 = ankle_rest - knee_rest
    w = target - hip                                              # (T, 3)
    d = np.linalg.norm(w, axis=-1)
    d_max = distance_for_line_angle(u1, u2, np.array([min_knee]))[0]
    d_min = 0.35 * (np.linalg.norm(u1) + np.linalg.norm(u2))
    d = np.clip(d, d_min, d_max)
    k = knee_angle_for_distance(u1, u2, d)                        # (T,)
    R_knee = rot_y(k)                                             # (T, 3, 3)
    v = u1 + np.einsum("tij,j->ti", R_knee, u2)                   # (T, 3) hip->ankle, rest hip frame
    e1 = _unit(v)
    n0 = _unit(np.array([0.0, 1.0, 0.0]) - (e1[:, 1:2]) * e1)     # flexion axis, orthogonal to e1
    F0 = np.stack([e1, n0, np.cross(e1, n0)], axis=-1)            # (T, 3, 3) columns
    f1 = _unit(w)
    n1 = np.cross(pole, f1)
    n1 = _unit(n1 - np.sum(n1 * f1, -1, keepdims=True) * f1)
    F1 = np.stack([f1, n1, np.cross(f1, n1)], axis=-1)
    R_hip = F1 @ np.swapaxes(F0, -1, -2)                          # (T, 3, 3)
    G_knee = R_hip @ R_knee
    R_ankle = np.swapaxes(G_knee, -1, -2) @ foot_R
    return R_hip, R_knee, R_ankle, k
