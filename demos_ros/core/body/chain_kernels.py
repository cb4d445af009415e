"""The per-frame kinematic chain of a few bodies, compiled (numba): joint rotations to world
joints and axis-angle poses in a few microseconds per body, for the 30 Hz loop, where the
batched torch version (``skinning.skin``, ``rotations``) spends ~1 ms in per-operation overhead
for one body.

    joints, body_aa = posed_joints(body_rot, hand_aa, rest, parents, A, t)

* ``body_rot`` (B, 21, 3, 3) body joint rotations (the prior's decoder), ``hand_aa`` (B, 30, 3)
  hand joints' axis-angle (left then right, the body model's hand PCA decoded), the root and
  the three face joints (jaw, eyes) at identity;
* ``rest`` (B, 55, 3) the shaped rest joints (SMPL-X frame), ``parents`` (55,) the tree (a
  parent before its child);
* ``A`` (B, 3, 3) = R_root @ R_WORLD_FROM_SMPLX and ``t`` (B, 3) the world pelvis: a joint's
  world position is t + A (x - x_pelvis).

Returns the world joints (B, 55, 3) and the body joints' axis-angle (B, 21, 3).  The arithmetic
is float64 and follows :mod:`demos_ros.core.rotations` (Rodrigues with its small-angle series;
matrix to quaternion by the largest of 4 q_i², canonical w >= 0, angle 2 atan2(|v|, w)), so it
equals the torch chain within float32 rounding (``test/test_body_chain_kernels.py``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["posed_joints", "warm_up"]

_SMALL = 1e-8                       # rotations._SMALL_ANGLE2: below it the series are used
_BODY, _FACE, _HAND = 21, 3, 30      # body, face (jaw, eyes), hand joints after the root


@njit(cache=True, nogil=True, boundscheck=False)
def _rodrigues(v, out):
    x, y, z = v[0], v[1], v[2]
    t2 = x * x + y * y + z * z
    if t2 < _SMALL:
        a = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        b = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        t = math.sqrt(t2)
        a = math.sin(t) / t
        b = (1.0 - math.cos(t)) / t2
    out[0, 0], out[0, 1], out[0, 2] = 1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y
    out[1, 0], out[1, 1], out[1, 2] = b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x
    out[2, 0], out[2, 1], out[2, 2] = b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)


@njit(cache=True, nogil=True, boundscheck=False)
def _axis_angle(R, out):
    m00, m01, m02 = R[0, 0], R[0, 1], R[0, 2]
    m10, m11, m12 = R[1, 0], R[1, 1], R[1, 2]
    m20, m21, m22 = R[2, 0], R[2, 1], R[2, 2]
    f = (1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22)
    best = 0
    for i in range(1, 4):
        if f[i] > f[best]:
            best = i
    if best == 0:
        q = (f[0], m21 - m12, m02 - m20, m10 - m01)
    elif best == 1:
        q = (m21 - m12, f[1], m10 + m01, m02 + m20)
    elif best == 2:
        q = (m02 - m20, m10 + m01, f[2], m21 + m12)
    else:
        q = (m10 - m01, m02 + m20, m21 + m12, f[3])
    n = math.sqrt(max(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], 1e-30))
    s = 1.0 / n if q[0] >= 0.0 else -1.0 / n                 # unit, w >= 0
    w, x, y, z = q[0] * s, q[1] * s, q[2] * s, q[3] * s
    n2 = x * x + y * y + z * z
    if n2 < _SMALL:
        ws = max(w, 0.5)
        ratio = (2.0 / ws) * (1.0 - n2 / (3.0 * ws * ws))
    else:
        nv = math.sqrt(n2)
        ratio = 2.0 * math.atan2(nv, w) / nv
    out[0], out[1], out[2] = x * ratio, y * ratio, z * ratio


@njit(cache=True, nogil=True, boundscheck=False)
def posed_joints(body_rot, hand_aa, rest, parents, A, t):
    """(world joints (B, 55, 3), body axis-angle (B, 21, 3)); see the module docstring."""
    B, J = rest.shape[0], rest.shape[1]
    world = np.empty((B, J, 3))
    body_aa = np.empty((B, _BODY, 3))
    rot = np.empty((J, 3, 3))
    GR = np.empty((J, 3, 3))
    Gt = np.empty((J, 3))
    for b in range(B):
        for j in range(J):                                   # local rotations: identity unless set below
            for r in range(3):
                for c in range(3):
                    rot[j, r, c] = 1.0 if r == c else 0.0
        for j in range(_BODY):
            rot[1 + j] = body_rot[b, j]
            _axis_angle(body_rot[b, j], body_aa[b, j])
        for j in range(_HAND):
            _rodrigues(hand_aa[b, j], rot[1 + _BODY + _FACE + j])
        GR[0] = rot[0]
        Gt[0] = rest[b, 0]
        for j in range(1, J):                                # world-of-joint = parent's @ [R_j | bone]
            p = parents[j]
            for r in range(3):
                Gt[j, r] = Gt[p, r]
                for c in range(3):
                    Gt[j, r] += GR[p, r, c] * (rest[b, j, c] - rest[b, p, c])
                    s = 0.0
                    for k in range(3):
                        s += GR[p, r, k] * rot[j, k, c]
                    GR[j, r, c] = s
        for j in range(J):
            for r in range(3):
                s = t[b, r]
                for c in range(3):
                    s += A[b, r, c] * (Gt[j, c] - Gt[0, c])
                world[b, j, r] = s
    return world, body_aa


def warm_up() -> None:
    """Compile (or load from the cache) the kernel."""
    B = 1
    eye = np.broadcast_to(np.eye(3), (B, _BODY, 3, 3)).copy()
    posed_joints(eye, np.zeros((B, _HAND, 3)), np.zeros((B, 1 + _BODY + _FACE + _HAND, 3)),
                 np.zeros(1 + _BODY + _FACE + _HAND, np.int64), np.broadcast_to(np.eye(3), (B, 3, 3)).copy(),
                 np.zeros((B, 3)))
