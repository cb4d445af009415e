"""A joint speed limit on the execution frame (beyond the paper): no joint moves more than
``loop.max_joint_step`` metres from one output frame to the next.

    pose, joints, body_pose = limit_joint_step(bj, prev_joints, prev_pose, t, r6, betas, pose, limit)

PoseNet decodes every frame's pose latent θp on its own; where its mixture of experts and the
prior's decoder meet a start pose or a route unlike the training windows, a foot can jump
between two frames (swing feet of the shipped networks up to 50 cm per frame inside single
hypotheses of 1 m/s walks, against ≤ 19 cm on the test windows).  A human swing foot peaks at
roughly 2.5-3 times the walking speed, ≈ 4-5 m/s at 1.4-1.6 m/s, i.e. 13-17 cm per frame at
30 FPS.

For a body whose largest joint step (world, pelvis motion included) from ``prev_joints``
exceeds ``limit``, the pose (θp ⊕ θh) is moved back towards the previous frame's pose:
P(s) = P_{T−1} + s (P_T − P_{T−1}), s ∈ [0, 1).  Joint displacement is close to linear in s
for the small latent steps of consecutive frames, so s = 0.97 limit / step (aiming 3 % inside
the limit), refined ``iters`` times from the step at the last s inside the bracket of the
largest s found within the limit and the smallest beyond it (halving the bracket when the
linear guess leaves it); the largest s found within the limit is kept, s = 0 (the previous
pose, one more decode) where none was.  Each try is one
:meth:`~demos_ros.core.synthesis.body_joints.BodyJoints.joints_and_pose` pass over the limited
bodies only.  The root (t, r6) is not touched: a body whose pelvis alone steps farther than
the limit keeps its pose (the divergence guard ``loop.max_step`` handles root jumps).  The
limited pose replaces frame 0 of the buffer, so the next frames catch up from it within the
same limit.

Cost (``bench/tick.py``, one thread, the other core busy): the loop's "blending" time p50 /
p99 0.84 / 1.67 ms without the limit, 0.96 / 7.87 ms with it (one body; four: 1.05 / 2.15 and
1.22 / 10.18 ms); tick p50 15.7 → 17.2 ms (one body), 18.7 → 21.2 ms (four).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from demos_ros.core.synthesis.body_joints import BodyJoints

__all__ = ["limit_joint_step", "limit_offset_step"]


def _largest_step(joints: np.ndarray, prev: np.ndarray) -> np.ndarray:
    return np.linalg.norm(joints - prev, axis=-1).max(axis=1)                  # (B,) m


def limit_joint_step(bj: BodyJoints, prev_joints: Optional[np.ndarray], prev_pose: Optional[np.ndarray],
                     t: np.ndarray, r6: np.ndarray, betas: np.ndarray, pose: np.ndarray,
                     limit: Optional[float], iters: int = 2, joints: Optional[np.ndarray] = None,
                     body_pose: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """-> (pose (B, 56), joints (B, 55, 3), body_pose (B, 21, 3)) of the execution frames at
    ``t (B, 3)``, ``r6 (B, 6)``, with the poses of bodies stepping farther than ``limit`` m from
    ``prev_joints (B, 55, 3)`` moved towards ``prev_pose (B, 56)``.  No limit or no previous
    frame, or no body beyond the limit: the arrays as given (not copied).  ``joints`` and
    ``body_pose`` of the given poses, when the caller has them, save their decode."""
    if joints is None or body_pose is None:
        joints, body_pose = bj.joints_and_pose(t, r6, betas, pose)
    if limit is None or prev_joints is None or prev_pose is None:
        return pose, joints, body_pose
    step = _largest_step(joints, prev_joints)
    pelvis = np.linalg.norm(joints[:, 0] - prev_joints[:, 0], axis=-1)          # (B,) the root's own step
    bad = np.flatnonzero((step > limit) & (pelvis < limit))
    if not len(bad):
        return pose, joints, body_pose
    pose, joints, body_pose = np.array(pose, np.float64), np.array(joints), np.array(body_pose)  # changed below
    delta = pose[bad] - prev_pose[bad]                                           # (b, 56)
    n = len(bad)
    lo, hi = np.zeros(n), np.ones(n)                     # s known within the limit, s known beyond it
    s, cur = np.ones(n), step[bad]
    best_j, best_bp = joints[bad].copy(), body_pose[bad].copy()
    for _ in range(max(1, iters)):
        guess = s * 0.97 * limit / np.maximum(cur, 1e-9)                         # linear in s, 3 % inside
        s = np.where((guess > lo) & (guess < hi), guess, 0.5 * (lo + hi))        # else halve the bracket
        j, bp = bj.joints_and_pose(t[bad], r6[bad], betas[bad], prev_pose[bad] + s[:, None] * delta)
        cur = _largest_step(j, prev_joints[bad])
        ok = cur <= limit
        take = ok & (s > lo)                                                     # the largest s within so far
        best_j[take], best_bp[take] = j[take], bp[take]
        lo, hi = np.where(take, s, lo), np.where(ok, hi, s)
    miss = np.flatnonzero(lo == 0)                       # none within: the previous pose at the new root
    if len(miss):
        best_j[miss], best_bp[miss] = bj.joints_and_pose(t[bad][miss], r6[bad][miss], betas[bad][miss],
                                                         prev_pose[bad][miss])
    pose[bad] = prev_pose[bad] + lo[:, None] * delta
    joints[bad], body_pose[bad] = best_j, best_bp
    return pose, joints, body_pose


def limit_offset_step(joints: np.ndarray, prev_joints: Optional[np.ndarray], offset: np.ndarray,
                      limit: Optional[float]) -> np.ndarray:
    """(B, 3) ``offset`` scaled down per body so that moving ``joints (B, 55, 3)`` by it keeps
    every joint within ``limit`` m of ``prev_joints``, or within the body's largest step before
    the offset where that is already beyond the limit: a root offset after the pose limit
    (no-skating, grounding) never makes the largest joint step exceed the limit, nor grow.

    For one joint with step ``d`` and offset ``o``, ``|d + c o| <= L`` holds for ``c`` between
    the roots of ``c^2 |o|^2 + 2 c d·o + |d|^2 - L^2``; the scale is the least upper root over
    the joints, in [0, 1].  No limit or no previous frame: the offset as given.
    """
    if limit is None or prev_joints is None:
        return offset
    d = joints - prev_joints                                                    # (B, J, 3)
    dd = np.sum(d * d, axis=-1)                                                 # (B, J)
    L = np.maximum(float(limit), np.sqrt(dd.max(axis=1)))                      # (B,) never worse than now
    oo = np.sum(offset * offset, axis=-1)                                       # (B,)
    do = np.einsum("bjc,bc->bj", d, offset)                                     # (B, J)
    disc = np.maximum(do * do - oo[:, None] * (dd - L[:, None] ** 2), 0.0)      # >= 0: c = 0 is inside
    upper = (-do + np.sqrt(disc)) / np.maximum(oo[:, None], 1e-18)              # (B, J) upper root
    c = np.clip(upper.min(axis=1), 0.0, 1.0)
    c = np.where(oo > 1e-18, c, 1.0)
    return offset * c[:, None]
