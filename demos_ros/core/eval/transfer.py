"""Sit-to-stand balance figures: trunk lean and pelvis over the feet at seat-off.

Shapes: T frames, J >= 22 joints (SMPL-X order, world frame, z up), N foot
points.  People rise from a seat by flexing the trunk forward ≈ 30–45° and
bringing the centre of mass over the feet *before* the buttocks leave the
seat (``MOTION_FACTS``, "Sitting down / standing up"); these functions
measure that on any joint sequence:

* **heading** (T, 2): the horizontal direction the body faces, normal to the
  hip line (left hip -> right hip) turned to the front;
* **trunk lean** (T,) deg: angle of the pelvis -> neck line from vertical,
  signed positive when the neck is ahead of the pelvis along the heading;
* **seat-off**: the first frame from which a height (the pelvis, or the
  lowest gluteus vertex) stays more than ``rise`` above its seated value
  (frame 0), or the first frame a planned gluteus contact ends;
* **foot support** (T, 2): the rearmost and foremost projection of the foot
  points (heel and toe vertices; or the ankle and foot joints, a narrower,
  conservative stand-in) on the heading;
* :func:`sit_to_stand`: lean and the pelvis's place in the support at
  seat-off, the peak lean and when it comes.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core.eval.checks import EvalInputError, as_array

__all__ = ["PELVIS", "NECK", "HIPS", "ANKLES", "FEET", "SitToStand", "body_heading", "trunk_lean",
           "seat_off_frame", "seat_off_from_contact", "foot_support", "sit_to_stand"]

PELVIS, NECK = 0, 12          # SMPL-X joint indices
HIPS = (1, 2)                 # left, right hip
ANKLES = (7, 8)               # left, right ankle
FEET = (10, 11)               # left, right foot (ball of the foot)


@dataclass(frozen=True)
class SitToStand:
    """Balance figures of one sit-to-stand (see :func:`sit_to_stand`)."""

    seat_off: int                     # frame the buttocks leave the seat
    lean_at_seat_off_deg: float       # trunk lean at seat-off (norm 30-45 deg)
    pelvis_ahead_of_heel: float       # m along the heading, > 0: pelvis ahead of the rear end of the support
    pelvis_behind_toe: float          # m along the heading, > 0: pelvis behind the front end of the support
    within_support: bool              # both of the above >= 0
    peak_lean_deg: float              # largest trunk lean over the sequence
    peak_lean_after_seat_off_s: float  # s, when the peak comes (< 0: before seat-off)

    def as_dict(self) -> dict:
        return asdict(self)


def _joints(joints) -> np.ndarray:
    j = as_array("joints", joints, 3, (None, 3))
    if j.shape[1] < 22:
        raise EvalInputError(f"joints: need the 22 SMPL-X body joints (T, >=22, 3), got shape {j.shape}")
    if len(j) == 0:
        raise EvalInputError("joints: the sequence has no frames")
    return j


def body_heading(joints) -> np.ndarray:
    """(T, 2) unit horizontal facing direction from the hip line of ``joints (T, J, 3)``."""
    j = _joints(joints)
    left = j[:, HIPS[0], :2] - j[:, HIPS[1], :2]                  # (T, 2) right hip -> left hip
    fwd = np.stack([left[:, 1], -left[:, 0]], axis=1)             # left x up = forward
    n = np.linalg.norm(fwd, axis=1, keepdims=True)
    if (n < 1e-6).any():
        raise EvalInputError("joints: the hips coincide in the horizontal plane; no heading")
    return fwd / n


def trunk_lean(joints, heading=None) -> np.ndarray:
    """(T,) deg, pelvis -> neck line from vertical, + forward along ``heading (T, 2)``
    (default :func:`body_heading`)."""
    j = _joints(joints)
    h = body_heading(j) if heading is None else as_array("heading", heading, 2, (2,))
    v = j[:, NECK] - j[:, PELVIS]                                 # (T, 3)
    ahead = np.einsum("tk,tk->t", v[:, :2], h)
    side = np.linalg.norm(v[:, :2] - ahead[:, None] * h, axis=1)
    ang = np.degrees(np.arctan2(np.hypot(ahead, side), v[:, 2]))
    return np.where(ahead >= 0.0, ang, -ang)


def seat_off_frame(height, rise: float = 0.01) -> int:
    """First frame from which ``height (T,)`` stays more than ``rise`` m above ``height[0]``
    (the seated value); raises when it never does."""
    z = as_array("height", height, 1)
    up = z > z[0] + rise
    stays = np.flip(np.logical_and.accumulate(np.flip(up)))       # up from here to the end
    if not stays.any():
        raise EvalInputError(f"height: never rises {rise} m above its first (seated) value for good; "
                             "pass the frames of a sit-to-stand that ends standing")
    return int(np.argmax(stays))


def seat_off_from_contact(contact) -> int:
    """First frame after which a planned gluteus ``contact (T,)`` (bool) is off for good."""
    c = np.asarray(contact, dtype=bool)
    if c.ndim != 1 or not c[0]:
        raise EvalInputError("contact: expected (T,) gluteus contacts starting seated (True at frame 0)")
    on = np.flatnonzero(c)
    if on[-1] == len(c) - 1:
        raise EvalInputError("contact: the gluteus never leaves the seat in these frames")
    return int(on[-1] + 1)


def foot_support(points, heading) -> np.ndarray:
    """(T, 2) rear and front end of the foot support along ``heading (T, 2)``: the
    smallest and largest projection of the foot ``points (T, N, 3)``."""
    p = as_array("points", points, 3, (None, 3))
    h = as_array("heading", heading, 2, (2,))
    if len(p) != len(h):
        raise EvalInputError(f"points has {len(p)} frames, heading {len(h)}")
    s = np.einsum("tnk,tk->tn", p[..., :2], h)                    # (T, N)
    return np.stack([s.min(1), s.max(1)], axis=1)


def sit_to_stand(joints, seat_off: int, foot_points=None, fps: float = FPS) -> SitToStand:
    """Balance figures of a sit-to-stand in ``joints (T, J, 3)`` with seat-off at frame ``seat_off``.

    ``foot_points (T, N, 3)``: heel and toe points of both feet (e.g. the body
    model's heel and toe vertices); default the ankle and foot joints.  The
    heading is the body's at seat-off.
    """
    j = _joints(joints)
    T = len(j)
    if not 0 <= seat_off < T:
        raise EvalInputError(f"seat_off: frame {seat_off} outside the {T} frames")
    h = np.broadcast_to(body_heading(j[seat_off:seat_off + 1])[0], (T, 2))
    pts = j[:, list(ANKLES + FEET)] if foot_points is None else foot_points
    sup = foot_support(pts, h)[seat_off]                          # (2,) rear, front
    s_pelvis = float(j[seat_off, PELVIS, :2] @ h[0])
    lean = trunk_lean(j, h)
    peak = int(np.argmax(lean))
    ahead, behind = s_pelvis - float(sup[0]), float(sup[1]) - s_pelvis
    return SitToStand(seat_off=int(seat_off), lean_at_seat_off_deg=float(lean[seat_off]),
                      pelvis_ahead_of_heel=ahead, pelvis_behind_toe=behind,
                      within_support=bool(ahead >= 0.0 and behind >= 0.0),
                      peak_lean_deg=float(lean[peak]), peak_lean_after_seat_off_s=(peak - seat_off) / fps)
