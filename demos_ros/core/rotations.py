"""Batched rotation conversions for numpy arrays and torch tensors.

Every public function accepts a ``numpy.ndarray`` or a ``torch.Tensor`` with
any number of leading batch dimensions ``...`` and returns the same kind of
array with the same floating dtype (float32 stays float32, float64 stays
float64; integer/list inputs become float64 numpy arrays).  The torch paths
are pure torch ops (no numpy round trip), so they run on any device and are
differentiable; every square root and division is guarded so that gradients
stay finite at the identity and at 180-degree rotations.

Representations and conventions
-------------------------------
* **axis-angle** ``(..., 3)``: rotation vector ``v = angle * unit_axis``,
  angle in radians.  ``matrix_to_axis_angle`` returns angles in ``[0, pi]``.
* **rotation matrix** ``(..., 3, 3)``: acts on column vectors, ``x' = R @ x``.
  The columns of ``R`` are the body's axes expressed in the parent/world frame.
* **quaternion** ``(..., 4)`` in the order ``(w, x, y, z)`` (scalar first),
  unit norm.  Functions that *return* quaternions give the canonical one of
  the pair ``{q, -q}``, namely ``w >= 0``.
* **6-D** ``(..., 6)`` continuous representation (Zhou et al., "On the
  Continuity of Rotation Representations in Neural Networks", CVPR 2019):
  ``r6 = concat(R[..., :, 0], R[..., :, 1])`` -- the first two COLUMNS of
  ``R``, column 0 first.  ``rot6d_to_matrix`` rebuilds ``R`` by Gram-Schmidt:
  ``b1 = normalize(a1)``, ``b2 = normalize(a2 - (b1.a2) b1)``,
  ``b3 = b1 x b2`` and ``R = [b1 b2 b3]`` (as columns).  This is the root
  orientation ``r in R^6`` of the paper (section 3.1).
* **yaw**: heading angle (radians, in ``(-pi, pi]``) about the world ``z``
  axis (REP-103, z up) of the body's forward axis; by default the forward
  axis is the body's ``x`` axis, i.e. ``yaw = atan2(R[1, 0], R[0, 0])``.
  ``matrix_from_yaw`` is the rotation by ``yaw`` about world ``z``.
* **body heading**: ``body_heading`` is the heading of a *body* in any
  posture (standing, reclining, lying on the back, side or front), continuous
  as the body lies down; it equals the yaw of ``x`` while the body is upright.
  Use it wherever a body's heading is taken (heading-aligned frames,
  perception, datasets, networks, messages).
"""
from __future__ import annotations

from typing import Any, Union

import numpy as np

try:  # torch is a hard dependency of the project, but keep numpy usable alone
    import torch
except ImportError:  # pragma: no cover
    torch = None  # type: ignore[assignment]

ArrayLike = Union[np.ndarray, "torch.Tensor"]

__all__ = [
    "RotationShapeError",
    "axis_angle_to_matrix",
    "matrix_to_axis_angle",
    "quaternion_to_matrix",
    "matrix_to_quaternion",
    "axis_angle_to_quaternion",
    "quaternion_to_axis_angle",
    "rot6d_to_matrix",
    "matrix_to_rot6d",
    "axis_angle_to_rot6d",
    "rot6d_to_axis_angle",
    "yaw_of_matrix",
    "body_heading",
    "matrix_from_yaw",
]

#: Below this squared angle (rad^2) the Taylor series are used instead of the
#: closed forms; the series error there is < 1e-16 in float64.
_SMALL_ANGLE2 = 1e-6


class RotationShapeError(ValueError):
    """An input does not have the trailing shape a conversion expects."""


# --------------------------------------------------------------------------
# Backend shims: the same math on numpy or torch.
# --------------------------------------------------------------------------
class _NumpyOps:
    @staticmethod
    def stack(xs, axis):
        return np.stack(xs, axis=axis)

    @staticmethod
    def cat(xs, axis):
        return np.concatenate(xs, axis=axis)

    sqrt = staticmethod(np.sqrt)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    where = staticmethod(np.where)

    @staticmethod
    def clamp_min(x, lo):
        return np.maximum(x, lo)

    @staticmethod
    def sum(x, axis, keepdims=False):
        return np.sum(x, axis=axis, keepdims=keepdims)

    @staticmethod
    def argmax(x, axis):
        return np.argmax(x, axis=axis)

    @staticmethod
    def take_along(x, idx, axis):
        return np.take_along_axis(x, idx, axis=axis)

    @staticmethod
    def expand_dims(x, axis):
        return np.expand_dims(x, axis)

    @staticmethod
    def cross(a, b):
        return np.cross(a, b)

    @staticmethod
    def sign_nonneg(x):
        """+1 where x >= 0, -1 elsewhere."""
        return np.where(x >= 0, 1.0, -1.0).astype(x.dtype)

    @staticmethod
    def full_like(x, value):
        return np.full_like(x, value)


class _TorchOps:
    @staticmethod
    def stack(xs, axis):
        return torch.stack(xs, dim=axis)

    @staticmethod
    def cat(xs, axis):
        return torch.cat(xs, dim=axis)

    sqrt = staticmethod(lambda x: torch.sqrt(x))
    sin = staticmethod(lambda x: torch.sin(x))
    cos = staticmethod(lambda x: torch.cos(x))
    atan2 = staticmethod(lambda y, x: torch.atan2(y, x))

    @staticmethod
    def where(c, a, b):
        return torch.where(c, a, b)

    @staticmethod
    def clamp_min(x, lo):
        return torch.clamp(x, min=lo)

    @staticmethod
    def sum(x, axis, keepdims=False):
        return torch.sum(x, dim=axis, keepdim=keepdims)

    @staticmethod
    def argmax(x, axis):
        return torch.argmax(x, dim=axis)

    @staticmethod
    def take_along(x, idx, axis):
        return torch.take_along_dim(x, idx, dim=axis)

    @staticmethod
    def expand_dims(x, axis):
        return torch.unsqueeze(x, axis)

    @staticmethod
    def cross(a, b):
        return torch.linalg.cross(a, b, dim=-1)

    @staticmethod
    def sign_nonneg(x):
        return torch.where(x >= 0, torch.ones_like(x), -torch.ones_like(x))

    @staticmethod
    def full_like(x, value):
        return torch.full_like(x, value)


def _prepare(x: Any, last: tuple[int, ...], name: str):
    """Return (array, ops) with a floating dtype and a checked trailing shape."""
    if torch is not None and isinstance(x, torch.Tensor):
        if not torch.is_floating_point(x):
            x = x.to(torch.get_default_dtype())
        ops: Any = _TorchOps
    else:
        x = np.asarray(x)
        if not np.issubdtype(x.dtype, np.floating):
            x = x.astype(np.float64)
        ops = _NumpyOps
    n = len(last)
    if x.ndim < n or tuple(x.shape[x.ndim - n:]) != last:
        raise RotationShapeError(
            f"{name}: expected an array of shape (..., {', '.join(map(str, last))}), "
            f"got shape {tuple(x.shape)}; add or reshape the trailing dimensions"
        )
    return x, ops


def _skew_terms(v, ops):
    """Components of the cross-product matrix of v (..., 3)."""
    return v[..., 0], v[..., 1], v[..., 2]


def _matrix_from_rows(rows, ops):
    """rows: 3 lists of 3 arrays (...,) -> (..., 3, 3)."""
    return ops.stack([ops.stack(r, -1) for r in rows], -2)


# --------------------------------------------------------------------------
# axis-angle <-> matrix
# --------------------------------------------------------------------------
def axis_angle_to_matrix(aa: ArrayLike) -> ArrayLike:
    """Rodrigues' formula: (..., 3) rotation vectors -> (..., 3, 3) matrices.

    ``R = I + A K + B K^2`` with ``K = [v]_x`` (unnormalised),
    ``A = sin(t)/t`` and ``B = (1 - cos t)/t^2``; both use their Taylor
    series for tiny angles, so the result and its gradient are exact and
    finite at ``v = 0``.
    """
    aa, ops = _prepare(aa, (3,), "axis_angle_to_matrix")
    t2 = ops.sum(aa * aa, -1)  # (...,) squared angle
    small = t2 < _SMALL_ANGLE2
    t2_safe = ops.where(small, ops.full_like(t2, 1.0), t2)
    t = ops.sqrt(t2_safe)
    a_big = ops.sin(t) / t
    b_big = (1.0 - ops.cos(t)) / t2_safe
    a_small = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
    b_small = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    A = ops.where(small, a_small, a_big)
    B = ops.where(small, b_small, b_big)
    x, y, z = _skew_terms(aa, ops)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    # I + A K + B K^2, with K^2 = v v^T - |v|^2 I
    rows = [
        [1.0 - B * (yy + zz), B * xy - A * z, B * xz + A * y],
        [B * xy + A * z, 1.0 - B * (xx + zz), B * yz - A * x],
        [B * xz - A * y, B * yz + A * x, 1.0 - B * (xx + yy)],
    ]
    return _matrix_from_rows(rows, ops)  # (..., 3, 3)


def matrix_to_axis_angle(R: ArrayLike) -> ArrayLike:
    """(..., 3, 3) rotation matrices -> (..., 3) rotation vectors, angle in [0, pi].

    Goes through the quaternion (largest-component selection), which is
    well conditioned everywhere including angles near 0 and near pi.
    """
    return quaternion_to_axis_angle(matrix_to_quaternion(R))


# --------------------------------------------------------------------------
# quaternion <-> matrix
# --------------------------------------------------------------------------
def quaternion_to_matrix(q: ArrayLike) -> ArrayLike:
    """(..., 4) quaternions (w, x, y, z) -> (..., 3, 3); q need not be unit."""
    q, ops = _prepare(q, (4,), "quaternion_to_matrix")
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    n2 = ops.clamp_min(w * w + x * x + y * y + z * z, 1e-30)
    s = 2.0 / n2
    rows = [
        [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
        [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
        [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
    ]
    return _matrix_from_rows(rows, ops)


def matrix_to_quaternion(R: ArrayLike) -> ArrayLike:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (w, x, y, z), w >= 0.

    Four candidate quaternions are formed, each divided by one of
    ``|w|, |x|, |y|, |z|``; the candidate with the largest divisor is kept
    (Shepperd's method), so no division by a small number happens.
    """
    R, ops = _prepare(R, (3, 3), "matrix_to_quaternion")
    m00, m01, m02 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    m10, m11, m12 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    m20, m21, m22 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    # 4 q_i^2 for i = w, x, y, z
    f = ops.stack(
        [
            1.0 + m00 + m11 + m22,
            1.0 + m00 - m11 - m22,
            1.0 - m00 + m11 - m22,
            1.0 - m00 - m11 + m22,
        ],
        -1,
    )  # (..., 4)
    # candidate i scaled by 4 q_i:  rows are (w, x, y, z) * 4 q_i
    cand = ops.stack(
        [
            ops.stack([f[..., 0], m21 - m12, m02 - m20, m10 - m01], -1),
            ops.stack([m21 - m12, f[..., 1], m10 + m01, m02 + m20], -1),
            ops.stack([m02 - m20, m10 + m01, f[..., 2], m21 + m12], -1),
            ops.stack([m10 - m01, m02 + m20, m21 + m12, f[..., 3]], -1),
        ],
        -2,
    )  # (..., 4 candidates, 4 components)
    # 2 |q_i| = sqrt(4 q_i^2); the clamp keeps sqrt's gradient finite for the
    # unselected candidates (their upstream gradient is zero).
    denom = 2.0 * ops.sqrt(ops.clamp_min(f, 1e-12))  # (..., 4) = 4 |q_i|
    # the chosen candidate has 4 q_i^2 >= 1, so a floor of 0.1 never binds for it
    cand = cand / ops.expand_dims(ops.clamp_min(denom, 0.1), -1)
    best = ops.argmax(f, -1)  # (...,)
    idx = ops.expand_dims(ops.expand_dims(best, -1), -1)  # (..., 1, 1)
    q = ops.take_along(cand, idx, -2)[..., 0, :]  # (..., 4)
    return _canonical_quaternion(q, ops)


def _canonical_quaternion(q, ops):
    """Normalise and flip to w >= 0."""
    n = ops.sqrt(ops.clamp_min(ops.sum(q * q, -1, keepdims=True), 1e-30))
    q = q / n
    return q * ops.sign_nonneg(q[..., :1])


# --------------------------------------------------------------------------
# axis-angle <-> quaternion
# --------------------------------------------------------------------------
def axis_angle_to_quaternion(aa: ArrayLike) -> ArrayLike:
    """(..., 3) rotation vectors -> (..., 4) unit quaternions (w, x, y, z), w >= 0."""
    aa, ops = _prepare(aa, (3,), "axis_angle_to_quaternion")
    t2 = ops.sum(aa * aa, -1, keepdims=True)  # (..., 1)
    small = t2 < _SMALL_ANGLE2
    t2_safe = ops.where(small, ops.full_like(t2, 1.0), t2)
    t = ops.sqrt(t2_safe)
    # sin(t/2)/t and its series 1/2 - t^2/48 + t^4/3840
    k = ops.where(small, 0.5 - t2 / 48.0 + t2 * t2 / 3840.0, ops.sin(0.5 * t) / t)
    w = ops.where(small, 1.0 - t2 / 8.0 + t2 * t2 / 384.0, ops.cos(0.5 * t))
    q = ops.cat([w, aa * k], -1)  # (..., 4)
    return _canonical_quaternion(q, ops)


def quaternion_to_axis_angle(q: ArrayLike) -> ArrayLike:
    """(..., 4) quaternions (w, x, y, z) -> (..., 3) rotation vectors, angle in [0, pi].

    ``angle = 2 atan2(|xyz|, |w|)`` is accurate for every angle; the factor
    ``angle / |xyz|`` uses its series for tiny ``|xyz|``.
    """
    q, ops = _prepare(q, (4,), "quaternion_to_axis_angle")
    q = _canonical_quaternion(q, ops)  # unit, w >= 0
    w = q[..., :1]
    v = q[..., 1:]
    n2 = ops.sum(v * v, -1, keepdims=True)  # (..., 1) = sin^2(angle/2)
    small = n2 < _SMALL_ANGLE2
    n = ops.sqrt(ops.where(small, ops.full_like(n2, 1.0), n2))
    ratio_big = 2.0 * ops.atan2(n, w) / n
    # 2 atan(n/w)/n ~ (2/w)(1 - n^2/(3 w^2)); w ~ 1 in this branch
    w_safe = ops.clamp_min(w, 0.5)
    ratio_small = (2.0 / w_safe) * (1.0 - n2 / (3.0 * w_safe * w_safe))
    ratio = ops.where(small, ratio_small, ratio_big)
    return v * ratio


# --------------------------------------------------------------------------
# 6-D <-> matrix
# --------------------------------------------------------------------------
def rot6d_to_matrix(r6: ArrayLike) -> ArrayLike:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt; see the module docstring."""
    r6, ops = _prepare(r6, (6,), "rot6d_to_matrix")
    a1 = r6[..., 0:3]
    a2 = r6[..., 3:6]
    b1 = a1 / ops.sqrt(ops.clamp_min(ops.sum(a1 * a1, -1, keepdims=True), 1e-24))
    u2 = a2 - ops.sum(b1 * a2, -1, keepdims=True) * b1
    b2 = u2 / ops.sqrt(ops.clamp_min(ops.sum(u2 * u2, -1, keepdims=True), 1e-24))
    b3 = ops.cross(b1, b2)
    return ops.stack([b1, b2, b3], -1)  # columns -> (..., 3, 3)


def matrix_to_rot6d(R: ArrayLike) -> ArrayLike:
    """(..., 3, 3) -> (..., 6) = concat(first column, second column)."""
    R, ops = _prepare(R, (3, 3), "matrix_to_rot6d")
    return ops.cat([R[..., :, 0], R[..., :, 1]], -1)


def axis_angle_to_rot6d(aa: ArrayLike) -> ArrayLike:
    """(..., 3) rotation vectors -> (..., 6)."""
    return matrix_to_rot6d(axis_angle_to_matrix(aa))


def rot6d_to_axis_angle(r6: ArrayLike) -> ArrayLike:
    """(..., 6) -> (..., 3) rotation vectors, angle in [0, pi]."""
    return matrix_to_axis_angle(rot6d_to_matrix(r6))


# --------------------------------------------------------------------------
# yaw (heading about world z)
# --------------------------------------------------------------------------
def yaw_of_matrix(R: ArrayLike, forward_axis: int = 0) -> ArrayLike:
    """(..., 3, 3) -> (...,) heading of the body's forward axis about world z.

    ``forward_axis`` picks which body axis is "forward" (0 = x, the default,
    1 = y).  The heading is the angle of that axis' horizontal projection
    measured from world +x towards world +y, in ``(-pi, pi]``.  It is
    undefined (returned as ``atan2(0, 0) = 0``) when the axis is vertical.
    """
    R, ops = _prepare(R, (3, 3), "yaw_of_matrix")
    if forward_axis not in (0, 1):
        raise ValueError(
            f"yaw_of_matrix: forward_axis must be 0 (x) or 1 (y), got {forward_axis!r}"
        )
    return ops.atan2(R[..., 1, forward_axis], R[..., 0, forward_axis])


#: body_heading blends the head direction in while |x_z|, the height of the
#: body's forward axis, rises from 0.35 (20 deg of pitch) to 0.95 (72 deg).
_HEADING_BLEND = (0.35, 0.95)


def body_heading(R: ArrayLike) -> ArrayLike:
    """(..., 3, 3) body orientations -> (...,) body heading about world z, in ``(-pi, pi]``.

    The heading is the angle of ``h = P(x) - w x_z P(z)``, where ``x``
    (forward) and ``z`` (up, towards the head) are the body's axes, ``P``
    drops the vertical component, ``x_z`` is the height of ``x`` and ``w``
    rises smoothly (smoothstep) from 0 to 1 while ``|x_z|`` goes from 0.35 to
    0.95.  So:

    * while the body is within 20 deg of upright (standing, walking, sitting
      upright) ``w = 0`` and the heading is exactly the yaw of ``x``
      (:func:`yaw_of_matrix`);
    * a body reclining or pitching forward about its own ``y`` axis keeps
      that heading, because the head's horizontal offset ``-x_z P(z)`` points
      the same way as ``P(x)``;
    * lying on the back (``x`` up) it points from the head to the feet, the
      way the body faced while it sat down and lay back; lying face down it
      points from the feet to the head.

    The heading is continuous in the orientation wherever ``h != 0``: ``|h| >=
    0.8`` for every body whose head is not below its pelvis.  Only for some
    head-down orientations can ``h`` vanish; there the heading of the body's
    ``y`` (left) axis turned by -90 deg is used.
    """
    R, ops = _prepare(R, (3, 3), "body_heading")
    lo, hi = _HEADING_BLEND
    xz = R[..., 2, 0]                                        # (...,) height of the forward axis
    u = (ops.sqrt(xz * xz) - lo) / (hi - lo)
    u = ops.where(u < 0.0, u * 0.0, ops.where(u > 1.0, u * 0.0 + 1.0, u))
    wxz = u * u * (3.0 - 2.0 * u) * xz                       # (...,) w x_z
    hx = R[..., 0, 0] - wxz * R[..., 0, 2]                   # (...,) P(x) - w x_z P(z), world x
    hy = R[..., 1, 0] - wxz * R[..., 1, 2]                   # (...,) world y
    degenerate = hx * hx + hy * hy < 1e-8
    hx = ops.where(degenerate, R[..., 1, 1], hx)             # y turned by -90 deg: (y_y, -y_x)
    hy = ops.where(degenerate, -R[..., 0, 1], hy)
    return ops.atan2(hy, hx)


def matrix_from_yaw(yaw: ArrayLike) -> ArrayLike:
    """(...,) angles -> (..., 3, 3) rotations about world z by ``yaw``."""
    if torch is not None and isinstance(yaw, torch.Tensor):
        if not torch.is_floating_point(yaw):
            yaw = yaw.to(torch.get_default_dtype())
        ops: Any = _TorchOps
    else:
        yaw = np.asarray(yaw)
        if not np.issubdtype(yaw.dtype, np.floating):
            yaw = yaw.astype(np.float64)
        ops = _NumpyOps
    c, s = ops.cos(yaw), ops.sin(yaw)
    zero = c * 0.0
    one = zero + 1.0
    rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return _matrix_from_rows(rows, ops)
