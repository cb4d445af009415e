"""Procedural stand-in for the SMPL-X body model, built by this project.

The real SMPL-X files are licence-gated, so demos_ros builds a model of its
own with exactly the layout ``smplx`` loads (``SMPLX_<GENDER>.npz``):

* ``v_template (10475, 3)`` and ``f (F, 3)``: a union of closed, rounded
  tubes and ellipsoids, one or more per body segment (pelvis, three spine
  segments, neck, head with nose, ears, eyes and jaw, collars, upper arms,
  forearms, palms, 3 phalanges x 5 fingers per hand, thighs, shins, feet,
  toes), exactly 10 475 vertices like SMPL-X;
* the SMPL-X 55-joint kinematic tree (:mod:`demos_ros.core.body.joints`) with
  adult proportions: neutral stature 1.70 m, pelvis 0.95 m above the floor,
  legs 0.5 x stature, shoulder width 0.23 x stature; T-pose at rest like
  SMPL-X;
* ``J_regressor (55, 10475)``: every joint is the linear interpolation of the
  mean of two vertex rings of a tube whose axis passes through the joint, so
  it reproduces the rest joints exactly and follows shape changes;
* ``weights (10475, 55)``: each vertex follows the bone of its segment and
  blends smoothly (smoothstep over a per-segment band, 50/50 on the joint
  plane) into the parent bone near the segment's start and into child bones
  near its end -- shoulders, elbows, wrists, hips, knees, ankles, spine, neck;
* ``shapedirs (10475, 3, 20)``: 10 shape directions (per unit beta, see
  :data:`SHAPE_DIRECTIONS`; 0 = stature, 1 = girth) and 10 expression
  directions (zero);
* ``posedirs (10475, 3, 486)``: zero (no pose correctives);
* ``hands_componentsl/r (45, 45)``: orthonormal hand-pose bases whose first
  components are whole-hand curl, thumb opposition, finger spread and
  index-to-pinky curl gradient; ``hands_meanl/r``: a relaxed, slightly curled
  hand;
* ``lmk_faces_idx (51,)``, ``lmk_bary_coords (51, 3)``: 51 face landmarks on
  the front of the head;
* the vertex ids ``smplx`` hard-codes as keypoints (``smplx.vertex_ids``
  'smplx' table: nose, eyes, ears, big/small toes, heels, fingertips) are
  placed on the matching body parts (nose tip, front of each eyeball, outer
  ear, front corners of the toes, back of the heel, tip of each finger).

Geometry is in SMPL-X's own convention -- y up, the body faces +z, the body's
left is +x, metres -- so the real files drop in without any code change.  The
template's pelvis sits near ``(0, -0.35, 0)`` as in the real files.

Everything is deterministic.  :func:`ensure_standin` writes the three files
to ``<cache>/body_models/smplx/`` (cache = ``$DEMOS_ROS_CACHE`` or
``~/.cache/demos_ros``) on first use; they are never committed.
"""
from __future__ import annotations

import dataclasses
import logging
import os
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import joints as J

log = logging.getLogger(__name__)

#: Bump whenever the generated geometry changes; cached files carrying
#: another version are regenerated.
STANDIN_VERSION = 2
NUM_VERTICES = 10475          # SMPL-X's vertex count
NUM_SHAPE_DIRS = 10           # betas
NUM_EXPRESSION_DIRS = 10      # expression (zero in the stand-in)
NUM_HAND_COMPONENTS = 45      # full hand-pose basis per hand
NUM_LANDMARKS = 51
TEMPLATE_PELVIS_Y = -0.35     # pelvis height in the template frame (as in SMPL-X)

#: What each shape direction does, per unit beta (SMPL-X frame).
SHAPE_DIRECTIONS = (
    "0: stature +7 cm (vertical stretch about the floor; feet stay on it)",
    "1: girth +10 % (radial growth of torso and limbs, +3 % hands/feet/head)",
    "2: shoulder breadth (+2 cm each side, chest +5 % wide)",
    "3: leg length +4 cm (upper body rides up)",
    "4: belly depth (+3 cm at the navel)",
    "5: arm length +4 cm",
    "6: hip width +8 %",
    "7: head size +8 %",
    "8: torso length +4 cm",
    "9: limb thickness +8 % (arms and legs only)",
)

#: smplx's hard-coded keypoint vertex ids (``smplx.vertex_ids.vertex_ids['smplx']``).
SMPLX_KEYPOINT_VERTEX_IDS: dict[str, int] = {
    "nose": 9120, "reye": 9929, "leye": 9448, "rear": 616, "lear": 6,
    "rthumb": 8079, "rindex": 7669, "rmiddle": 7794, "rring": 7905, "rpinky": 8022,
    "lthumb": 5361, "lindex": 4933, "lmiddle": 5058, "lring": 5169, "lpinky": 5286,
    "LBigToe": 5770, "LSmallToe": 5780, "LHeel": 8846,
    "RBigToe": 8463, "RSmallToe": 8474, "RHeel": 8635,
}

GENDERS = ("neutral", "male", "female")


class StandinError(RuntimeError):
    """The stand-in model could not be built or written."""


@dataclass(frozen=True)
class Proportions:
    """Body proportions of one stand-in variant (the variants differ only here)."""

    stature: float = 1.70        # m, floor to top of head
    shoulder_scale: float = 1.0  # lateral scale of collars/shoulders
    hip_scale: float = 1.0       # lateral scale of hips/legs
    girth: float = 1.0           # scale of every cross-section


PROPORTIONS = {
    "neutral": Proportions(),
    "male": Proportions(stature=1.78, shoulder_scale=1.07, hip_scale=0.97, girth=1.04),
    "female": Proportions(stature=1.64, shoulder_scale=0.93, hip_scale=1.06, girth=0.96),
}


# ---------------------------------------------------------------------------
# joints at rest
# ---------------------------------------------------------------------------
#: Left-side / central joint positions of the neutral 1.70 m body, as
#: (x lateral to the left, height above the floor, z forward) in metres.
_NEUTRAL_JOINTS = {
    "pelvis": (0.0, 0.95, 0.0),
    "left_hip": (0.09, 0.87, 0.0),
    "spine1": (0.0, 1.06, -0.01),
    "left_knee": (0.10, 0.50, 0.005),
    "spine2": (0.0, 1.18, -0.005),
    "left_ankle": (0.105, 0.085, -0.03),
    "spine3": (0.0, 1.30, 0.0),
    "left_foot": (0.11, 0.025, 0.09),
    "neck": (0.0, 1.48, -0.01),
    "left_collar": (0.07, 1.40, -0.01),
    "head": (0.0, 1.56, 0.02),
    "left_shoulder": (0.18, 1.40, -0.01),
    "left_elbow": (0.44, 1.40, -0.02),
    "left_wrist": (0.69, 1.40, -0.01),
    "jaw": (0.0, 1.55, 0.045),
}
#: finger -> (knuckle offset from the wrist (dx, dy, dz), direction, phalanx
#: lengths proximal/middle/distal-to-tip, radius)
_FINGERS = {
    "index": ((0.085, -0.004, 0.024), (1.0, 0.0, 0.0), (0.040, 0.024, 0.022), 0.0088),
    "middle": ((0.088, -0.004, 0.004), (1.0, 0.0, 0.0), (0.044, 0.028, 0.024), 0.0092),
    "pinky": ((0.076, -0.004, -0.032), (1.0, 0.0, -0.05), (0.032, 0.020, 0.019), 0.0078),
    "ring": ((0.083, -0.004, -0.014), (1.0, 0.0, -0.02), (0.041, 0.026, 0.022), 0.0086),
    "thumb": ((0.025, -0.012, 0.028), (1.0, -0.2, 1.0), (0.036, 0.030, 0.026), 0.0105),
}
_HEAD_CENTER = (0.0, 1.61, 0.02)       # head ellipsoid centre (x, height, z)
_HEAD_RADII = (0.075, 0.11, 0.10)      # semi-axes along x, y, z


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _scale_point(p, prop: Proportions, kind: str) -> np.ndarray:
    """Neutral (x, height, z) -> scaled variant, still relative to the floor."""
    s = prop.stature / 1.70
    x, y, z = p
    lateral = {"shoulder": prop.shoulder_scale, "hip": prop.hip_scale}.get(kind, 1.0)
    return np.array([x * s * lateral, y * s, z * s])


def rest_joints(prop: Proportions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest joint positions of one variant.

    Returns ``(joints (55, 3), finger_tips (2, 5, 3), floor_y)`` in the
    SMPL-X frame (y up, +z forward, +x left) with the pelvis at
    ``TEMPLATE_PELVIS_Y``.  ``finger_tips`` are the fingertip points (left
    hand first, fingers in :data:`joints.FINGER_NAMES` order).
    """
    s = prop.stature / 1.70
    out = np.zeros((J.NUM_JOINTS, 3))
    arm = ("collar", "shoulder", "elbow", "wrist")
    for name, p in _NEUTRAL_JOINTS.items():
        kind = "shoulder" if any(a in name for a in arm) else "hip" if any(
            leg in name for leg in ("hip", "knee", "ankle", "foot")) else ""
        q = _scale_point(p, prop, kind)
        if kind == "shoulder" and name != "left_collar":
            # arm segment lengths scale with stature, the root of the arm with breadth
            sh = _scale_point(_NEUTRAL_JOINTS["left_shoulder"], prop, "shoulder")
            q[0] = sh[0] + (p[0] - _NEUTRAL_JOINTS["left_shoulder"][0]) * s
        out[J.JOINT_INDEX[name]] = q
        if name.startswith("left_"):
            mirror = J.JOINT_INDEX["right_" + name[5:]]
            out[mirror] = q * np.array([-1.0, 1.0, 1.0])
    # eyes: on the front surface of the head ellipsoid
    eye_c, _ = _eye_geometry(prop)
    out[J.LEFT_EYE] = eye_c
    out[J.RIGHT_EYE] = eye_c * np.array([-1.0, 1.0, 1.0])
    # fingers
    tips = np.zeros((2, J.NUM_FINGERS, 3))
    wrist = out[J.JOINT_INDEX["left_wrist"]]
    for f, finger in enumerate(J.FINGER_NAMES):
        off, d, lengths, _ = _FINGERS[finger]
        d = _unit(np.asarray(d, float))
        p = wrist + np.asarray(off) * s
        base = J.LEFT_HAND_START + f * J.JOINTS_PER_FINGER
        for k in range(J.JOINTS_PER_FINGER):
            out[base + k] = p
            p = p + d * lengths[k] * s
        tips[0, f] = p
    for f in range(J.NUM_FINGERS):
        for k in range(J.JOINTS_PER_FINGER):
            left = J.LEFT_HAND_START + f * J.JOINTS_PER_FINGER + k
            out[left + J.NUM_HAND_JOINTS] = out[left] * np.array([-1.0, 1.0, 1.0])
    tips[1] = tips[0] * np.array([-1.0, 1.0, 1.0])
    floor_y = TEMPLATE_PELVIS_Y - out[0, 1]
    out[:, 1] += floor_y
    tips[..., 1] += floor_y
    return out, tips, floor_y


def _head_geometry(prop: Proportions) -> tuple[np.ndarray, np.ndarray]:
    s = prop.stature / 1.70
    return np.array(_HEAD_CENTER) * s, np.array(_HEAD_RADII) * s


def _head_front_z(prop: Proportions, x: float, y: float) -> float:
    c, r = _head_geometry(prop)
    q = 1.0 - (x / r[0]) ** 2 - ((y - c[1]) / r[1]) ** 2
    return float(c[2] + r[2] * np.sqrt(max(q, 0.0)))


def _eye_geometry(prop: Proportions) -> tuple[np.ndarray, float]:
    """Left eyeball centre (relative to the floor) and radius."""
    s = prop.stature / 1.70
    x, y, r = 0.032 * s, 1.625 * s, 0.012 * s
    return np.array([x, y, _head_front_z(prop, x, y) - 0.5 * r]), r


# ---------------------------------------------------------------------------
# part geometry: rounded tubes
# ---------------------------------------------------------------------------
@dataclass
class _Part:
    name: str
    side: str                 # "C" central, "L" left (mirrored into "R")
    bone: int                 # joint whose rotation drives the part
    a: np.ndarray             # axis start (the bone's joint for segments)
    b: np.ndarray             # axis end
    w_a: tuple[float, float]  # cross-section semi-axes (along e1, e2) at a
    w_b: tuple[float, float]  # ... at b
    rings: int
    segs: int
    e1_ref: tuple[float, float, float]  # reference for the first cross-section axis
    ext_a: float = 0.0        # extension of the tube beyond a
    ext_b: float = 0.0        # ... beyond b
    p: float = 0.6            # profile exponent: 1 = ellipsoid, < 1 = blunter ends
    blend: float = 0.0        # half-width (m) of the band blending into the parent bone
    blend_axis: tuple[float, float, float] | None = None  # default: the tube axis
    girth: str = "limb"       # which girth shape direction applies: torso/limb/extremity/head
    regress: tuple[int, ...] = ()  # joints regressed from this part's rings

    def axis(self) -> np.ndarray:
        return _unit(self.b - self.a)

    def blend_dir(self) -> np.ndarray:
        return self.axis() if self.blend_axis is None else _unit(np.asarray(self.blend_axis, float))


def _tube(part: _Part) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed rounded tube: (rings*segs + 2, 3) vertices, faces, ring index per vertex.

    Vertex order: start pole, rings from start to end (``segs`` each), end pole.
    Ring index: 0 start pole, 1..rings rings, rings+1 end pole.
    """
    u = part.axis()
    e1 = np.asarray(part.e1_ref, float)
    e1 = _unit(e1 - (e1 @ u) * u)
    e2 = np.cross(u, e1)
    start = part.a - part.ext_a * u
    L = np.linalg.norm(part.b - part.a) + part.ext_a + part.ext_b
    c = start + 0.5 * L * u
    R, S = part.rings, part.segs
    theta = np.pi * np.arange(1, R + 1) / (R + 1)            # (R,) polar angles
    ct, st = np.cos(theta), np.sin(theta)
    h = -0.5 * L * np.sign(ct) * np.abs(ct) ** part.p         # (R,) axial position
    rho = np.abs(st) ** part.p                                # (R,) radial profile
    # taper: semi-axes interpolated along the axis between a and b
    t = np.clip((h + 0.5 * L - part.ext_a) / max(L - part.ext_a - part.ext_b, 1e-9), 0, 1)
    w1 = part.w_a[0] + (part.w_b[0] - part.w_a[0]) * t
    w2 = part.w_a[1] + (part.w_b[1] - part.w_a[1]) * t
    phi = 2.0 * np.pi * np.arange(S) / S                      # (S,)
    ring = (c + h[:, None] * u)[:, None, :] + rho[:, None, None] * (
        (w1[:, None] * np.cos(phi))[..., None] * e1 + (w2[:, None] * np.sin(phi))[..., None] * e2
    )                                                          # (R, S, 3)
    verts = np.concatenate([start[None], ring.reshape(-1, 3), (start + L * u)[None]])
    ring_id = np.concatenate([[0], np.repeat(np.arange(1, R + 1), S), [R + 1]])
    idx = 1 + np.arange(R * S).reshape(R, S)
    nxt = np.roll(idx, -1, axis=1)
    faces = [np.stack([np.zeros(S, int), nxt[0], idx[0]], 1)]
    q0, q1, q2, q3 = idx[:-1], nxt[:-1], nxt[1:], idx[1:]
    faces.append(np.stack([q0, q1, q2], -1).reshape(-1, 3))
    faces.append(np.stack([q0, q2, q3], -1).reshape(-1, 3))
    last = R * S + 1
    faces.append(np.stack([np.full(S, last), idx[-1], nxt[-1]], 1))
    faces = np.concatenate(faces)
    if _signed_volume(verts, faces) < 0:
        faces = faces[:, ::-1]
    return verts, faces, ring_id


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


@dataclass(frozen=True)
class _Size:
    """One cross-section semi-axis of the table below: ``coef`` times the
    variant's ``unit``, then times each of ``then``, in order (resolved by
    :func:`_part_specs`).

    Units: ``"s"`` the stature scale (stature / 1.70 m), ``"g"`` girth x
    stature scale, ``"gh"`` ``"g"`` then the hip scale, ``"head_x"`` /
    ``"head_z"`` the head ellipsoid's semi-axis along x / z, ``"eye"`` the
    eyeball radius.
    """

    coef: float
    unit: str
    then: tuple[float, ...] = ()


def _s(c: float) -> _Size:
    return _Size(c, "s")


def _g(c: float) -> _Size:
    return _Size(c, "g")


def _gh(c: float) -> _Size:
    return _Size(c, "gh")


_Y, _Z = (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class _PartRow:
    """One row of :data:`_PART_TABLE`: a part of the left side or the middle.

    Joints are named as in :mod:`demos_ros.core.body.joints`; the axis ends
    are joint names or landmarks of :func:`_axis_points`; lengths are in
    metres of the neutral 1.70 m body (scaled with the stature).
    """

    name: str
    side: str                          # "C" central, "L" left (mirrored into "R")
    bone: str                          # joint whose rotation drives the part
    axis: tuple[str, str]              # axis start and end: joint names or landmarks
    w_a: tuple[_Size, _Size]           # cross-section semi-axes (along e1, e2) at the start
    w_b: tuple[_Size, _Size]           # ... at the end
    rings: int | None                  # None: from the chest/head fill resolution
    segs: int | None
    e1_ref: tuple[float, float, float]  # reference for the first cross-section axis
    ext: tuple[float, float] = (0.0, 0.0)  # extension of the tube beyond its start and end
    p: float = 0.6                     # profile exponent: 1 = ellipsoid, < 1 = blunter ends
    blend: float = 0.0                 # half-width of the band blending into the parent bone
    blend_axis: tuple[float, float, float] | None = None  # default: the tube axis
    girth: str = "limb"                # girth shape direction: torso/limb/extremity/head
    regress: tuple[str, ...] = ()      # joints regressed from this part's rings


def _finger_rows(finger: str) -> tuple[_PartRow, ...]:
    """The three phalanges of one left finger, knuckle outwards, tapering towards the tip."""
    radius = _FINGERS[finger][3]
    joint = [f"left_{finger}{k + 1}" for k in range(J.JOINTS_PER_FINGER)]
    ends = joint[1:] + [f"left_{finger}_tip"]
    return tuple(
        _PartRow(f"{finger}{k + 1}", "L", joint[k], (joint[k], ends[k]),
                 (_Size(radius, "g", (1.0 - 0.08 * k, 0.9)), _Size(radius, "g", (1.0 - 0.08 * k,))),
                 (_Size(radius, "g", (0.92 - 0.08 * k, 0.9)), _Size(radius, "g", (0.92 - 0.08 * k,))),
                 6, 8, _Y, (0.006, 0.0 if k == 2 else 0.004), p=0.7, blend=0.008,
                 girth="extremity", regress=(joint[k],))
        for k in range(J.JOINTS_PER_FINGER))


#: Every part of the left side and the middle, in vertex order (torso
#: central parts take e1 = z so that the x-mirror symmetry holds for any
#: number of segments).  The right side mirrors the "L" rows.
_PART_TABLE: tuple[_PartRow, ...] = (
    # --- torso and head (central)
    _PartRow("pelvis", "C", "pelvis", ("pelvis_bottom", "pelvis_top"), (_g(0.11), _gh(0.165)),
             (_g(0.105), _gh(0.15)), 20, 28, _Z, p=0.55, girth="torso", regress=("pelvis",)),
    _PartRow("abdomen", "C", "spine1", ("spine1", "spine2"), (_g(0.105), _g(0.145)),
             (_g(0.11), _g(0.145)), 16, 28, _Z, (0.04, 0.04), blend=0.05, girth="torso",
             regress=("spine1",)),
    _PartRow("lower_chest", "C", "spine2", ("spine2", "spine3"), (_g(0.11), _g(0.15)),
             (_g(0.115), _g(0.155)), 16, 28, _Z, (0.04, 0.04), blend=0.05, girth="torso",
             regress=("spine2",)),
    _PartRow("chest", "C", "spine3", ("spine3", "neck"), (_g(0.115), _g(0.16)),
             (_g(0.10), _g(0.15)), None, None, _Z, (0.04, 0.05), blend=0.05, girth="torso",
             regress=("spine3",)),
    _PartRow("neck", "C", "neck", ("neck", "head"), (_g(0.05), _g(0.055)),
             (_g(0.048), _g(0.052)), 10, 20, _Z, (0.04, 0.03), blend=0.03, girth="torso",
             regress=("neck",)),
    _PartRow("head", "C", "head", ("head_bottom", "head_top"), (_Size(1.0, "head_z"), _Size(1.0, "head_x")),
             (_Size(1.0, "head_z"), _Size(1.0, "head_x")), None, None, _Z, p=1.0, blend=0.03,
             blend_axis=_Y, girth="head", regress=("head",)),
    _PartRow("nose", "C", "head", ("nose_root", "nose_tip"), (_s(0.012), _s(0.011)),
             (_s(0.006), _s(0.007)), 6, 9, _Y, p=0.8, girth="head"),
    _PartRow("jaw", "C", "jaw", ("jaw", "chin"), (_s(0.03), _s(0.045)), (_s(0.022), _s(0.03)),
             8, 16, _Y, (0.015, 0.012), p=0.8, girth="head", regress=("jaw",)),
    # --- left side
    _PartRow("eye", "L", "left_eye_smplhf", ("left_eye_back", "left_eye_front"),
             (_Size(1.0, "eye"), _Size(1.0, "eye")), (_Size(1.0, "eye"), _Size(1.0, "eye")), 7, 8, _Y,
             p=1.0, girth="head", regress=("left_eye_smplhf",)),
    _PartRow("ear", "L", "head", ("left_ear_root", "left_ear_tip"), (_s(0.028), _s(0.012)),
             (_s(0.026), _s(0.008)), 6, 8, _Y, p=0.7, girth="head"),
    _PartRow("collar", "L", "left_collar", ("left_collar", "left_shoulder"), (_g(0.055), _g(0.06)),
             (_g(0.055), _g(0.055)), 10, 16, _Y, (0.02, 0.03), blend=0.04, girth="torso",
             regress=("left_collar",)),
    _PartRow("upper_arm", "L", "left_shoulder", ("left_shoulder", "left_elbow"),
             (_g(0.052), _g(0.05)), (_g(0.04), _g(0.04)), 24, 20, _Y, (0.04, 0.03), blend=0.05,
             regress=("left_shoulder",)),
    _PartRow("forearm", "L", "left_elbow", ("left_elbow", "left_wrist"), (_g(0.04), _g(0.042)),
             (_g(0.026), _g(0.033)), 24, 20, _Y, (0.03, 0.02), blend=0.04,
             regress=("left_elbow", "left_wrist")),
    _PartRow("palm", "L", "left_wrist", ("left_wrist", "left_knuckles"), (_g(0.017), _g(0.042)),
             (_g(0.014), _g(0.046)), 10, 14, _Y, (0.015, 0.008), blend=0.025, girth="extremity"),
    *(row for finger in J.FINGER_NAMES for row in _finger_rows(finger)),
    _PartRow("thigh", "L", "left_hip", ("left_hip", "left_knee"), (_g(0.085), _gh(0.085)),
             (_g(0.058), _g(0.06)), 26, 22, _Z, (0.06, 0.04), blend=0.06, regress=("left_hip",)),
    _PartRow("shin", "L", "left_knee", ("left_knee", "left_ankle"), (_g(0.058), _g(0.056)),
             (_g(0.038), _g(0.036)), 26, 22, _Z, (0.04, 0.035), blend=0.05,
             regress=("left_knee", "left_ankle")),
    _PartRow("foot", "L", "left_ankle", ("left_heel", "left_ball"), (_s(0.04), _g(0.034)),
             (_s(0.038), _g(0.046)), 14, 16, _Y, (0.0, 0.01), p=0.6, blend=0.025,
             blend_axis=(0.0, -1.0, 0.0), girth="extremity"),
    _PartRow("toes", "L", "left_foot", ("left_toe_base", "left_toe_tip"), (_s(0.025), _g(0.046)),
             (_s(0.02), _g(0.04)), 8, 12, _Y, (0.01, 0.0), p=0.6, blend=0.015,
             girth="extremity", regress=("left_foot",)),
)


def _axis_points(prop: Proportions, joints: np.ndarray, tips: np.ndarray,
                 floor_y: float) -> dict[str, np.ndarray]:
    """Every joint (by name) and the landmarks the part axes of :data:`_PART_TABLE` end at, (3,) each."""
    s = prop.stature / 1.70
    up = np.array(_Y)
    pts = {name: joints[i] for i, name in enumerate(J.JOINT_NAMES)}
    pel = pts["pelvis"]
    pts["pelvis_bottom"], pts["pelvis_top"] = pel - up * 0.12 * s, pel + up * 0.08 * s
    hc, hr = _head_geometry(prop)
    hc = hc + np.array([0.0, floor_y, 0.0])
    pts["head_bottom"], pts["head_top"] = hc - up * hr[1], hc + up * hr[1]
    ny = 1.585 * s + floor_y
    nz = _head_front_z(prop, 0.0, 1.585 * s)
    pts["nose_root"] = np.array([0.0, ny + 0.01 * s, nz - 0.012 * s])
    pts["nose_tip"] = np.array([0.0, ny - 0.012 * s, nz + 0.02 * s])
    pts["chin"] = np.array([0.0, 1.495 * s + floor_y, 0.095 * s])
    eye_c, eye_r = _eye_geometry(prop)
    eye_c = eye_c + np.array([0.0, floor_y, 0.0])
    pts["left_eye_back"] = eye_c - np.array(_Z) * eye_r
    pts["left_eye_front"] = eye_c + np.array(_Z) * eye_r
    ear_y = 1.60 * s + floor_y
    ear_x = hr[0] * 0.98
    pts["left_ear_root"] = np.array([ear_x - 0.01 * s, ear_y, hc[2] - 0.005 * s])
    pts["left_ear_tip"] = np.array([ear_x + 0.014 * s, ear_y, hc[2] - 0.01 * s])
    wrist = pts["left_wrist"]
    knuckles = 0.5 * (pts["left_middle1"] + pts["left_index1"])
    pts["left_knuckles"] = np.array([knuckles[0], wrist[1], wrist[2]])     # the palm's end, level with the wrist
    for f, finger in enumerate(J.FINGER_NAMES):
        pts[f"left_{finger}_tip"] = tips[0, f]
    ankle, ball = pts["left_ankle"], pts["left_foot"]
    pts["left_heel"] = np.array([ankle[0], floor_y + 0.04 * s, ankle[2] - 0.06 * s])
    pts["left_ball"] = np.array([ball[0], floor_y + 0.04 * s, ball[2]])
    pts["left_toe_base"] = np.array([ball[0], floor_y + 0.025 * s, ball[2]])
    pts["left_toe_tip"] = np.array([ball[0] + 0.005 * s, floor_y + 0.025 * s, ball[2] + 0.09 * s])
    return pts


def _part_specs(prop: Proportions, joints: np.ndarray, tips: np.ndarray,
                floor_y: float, fill: tuple[int, int, int, int]) -> list[_Part]:
    """Every part of the left side and the middle (:data:`_PART_TABLE`) for one variant.

    ``fill`` = (chest rings, chest segments, head rings, head segments).
    """
    s = prop.stature / 1.70
    g = prop.girth * s
    hw = prop.hip_scale
    _, head_r = _head_geometry(prop)
    _, eye_r = _eye_geometry(prop)
    units = {"s": (s,), "g": (g,), "gh": (g, hw), "head_x": (head_r[0],), "head_z": (head_r[2],),
             "eye": (eye_r,)}
    pts = _axis_points(prop, joints, tips, floor_y)
    resolution = {"chest": fill[:2], "head": fill[2:]}

    def size(w: _Size) -> float:
        v = w.coef
        for factor in units[w.unit] + w.then:
            v = v * factor
        return v

    parts = []
    for row in _PART_TABLE:
        rings, segs = (row.rings, row.segs) if row.rings is not None else resolution[row.name]
        parts.append(_Part(
            row.name, row.side, J.JOINT_INDEX[row.bone], pts[row.axis[0]], pts[row.axis[1]],
            (size(row.w_a[0]), size(row.w_a[1])), (size(row.w_b[0]), size(row.w_b[1])),
            rings, segs, row.e1_ref, row.ext[0] * s, row.ext[1] * s, p=row.p,
            blend=row.blend * s, blend_axis=row.blend_axis, girth=row.girth,
            regress=tuple(J.JOINT_INDEX[j] for j in row.regress)))
    return parts


def _mirror_part(p: _Part) -> _Part:
    m = np.array([-1.0, 1.0, 1.0])
    return dataclasses.replace(
        p, side="R", bone=J.MIRROR[p.bone], a=p.a * m, b=p.b * m,
        blend_axis=None if p.blend_axis is None else tuple(np.asarray(p.blend_axis) * m),
        regress=tuple(J.MIRROR[j] for j in p.regress))


def _all_parts(prop, joints, tips, floor_y, fill) -> list[_Part]:
    base = _part_specs(prop, joints, tips, floor_y, fill)
    return base + [_mirror_part(p) for p in base if p.side == "L"]


def _count(parts: list[_Part]) -> int:
    return sum(p.rings * p.segs + 2 for p in parts)


@lru_cache(maxsize=None)
def _fill_resolution() -> tuple[int, int, int, int]:
    """Chest and head resolution that makes the total exactly NUM_VERTICES."""
    prop = PROPORTIONS["neutral"]
    joints, tips, floor_y = rest_joints(prop)
    fixed = _all_parts(prop, joints, tips, floor_y, (1, 1, 1, 1))
    rest = NUM_VERTICES - (_count(fixed) - 2 * 3)  # chest and head counted as 1*1+2 = 3
    best = None
    for cr in range(14, 31):
        for cs in range(24, 41):
            left = rest - (cr * cs + 2) - 2
            for hr in range(18, 33):
                if left % hr == 0 and 20 <= left // hr <= 40:
                    hs = left // hr
                    score = abs(cr - 20) + abs(cs - 32) + abs(hr - 24) + abs(hs - 28)
                    if best is None or score < best[0]:
                        best = (score, (cr, cs, hr, hs))
    if best is None:
        raise StandinError("no chest/head resolution gives exactly 10475 vertices")
    return best[1]


# ---------------------------------------------------------------------------
# skinning weights, regressor, shape directions
# ---------------------------------------------------------------------------
def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _skinning_weights(verts: np.ndarray, part_of: np.ndarray, parts: list[_Part],
                      joints: np.ndarray) -> np.ndarray:
    """(V, 55) weights: own bone, blended into parent and child bones near joints."""
    V = len(verts)
    W = np.zeros((V, J.NUM_JOINTS))
    primary = {}  # bone -> the part that defines its blend band
    for p in parts:
        if p.blend > 0 and p.bone not in primary:
            primary[p.bone] = p
    for k, p in enumerate(parts):
        sel = np.nonzero(part_of == k)[0]
        v = verts[sel]                                        # (n, 3)
        w_other = np.zeros(len(sel))
        if p.blend > 0 and J.PARENTS[p.bone] >= 0:
            d = (v - joints[p.bone]) @ p.blend_dir()
            w_par = 1.0 - _smoothstep((d + p.blend) / (2 * p.blend))
            W[sel, J.PARENTS[p.bone]] += w_par
            w_other += w_par
        if p.blend > 0 or J.PARENTS[p.bone] < 0:   # rigid parts (nose, ears, eyes, jaw) stay rigid
            kids = [primary[c] for c in J.children(p.bone) if c in primary]
            for q in kids:
                u = q.blend_dir()
                rel = v - joints[q.bone]
                d = rel @ u
                w_c = _smoothstep((d + q.blend) / (2 * q.blend))
                if len(kids) > 1:
                    # several children (pelvis, chest, wrist): only near each child's axis
                    r_perp = np.linalg.norm(rel - d[:, None] * u, axis=1)
                    w_c = w_c * np.exp(-(r_perp / (1.5 * max(q.w_a))) ** 2)
                c = q.bone
                W[sel, c] += w_c
                w_other += w_c
        W[sel, p.bone] += np.clip(1.0 - w_other, 0.0, None)
    return W / W.sum(axis=1, keepdims=True)


def _joint_regressor(verts: np.ndarray, part_of: np.ndarray, ring_of: np.ndarray,
                     parts: list[_Part], joints: np.ndarray) -> np.ndarray:
    """(55, V): each joint = lerp of the means of two rings bracketing it on an axis."""
    Jr = np.zeros((J.NUM_JOINTS, len(verts)))
    for k, p in enumerate(parts):
        sel = np.nonzero(part_of == k)[0]
        u = p.axis()
        rings = ring_of[sel]
        ids = np.unique(rings)
        means = np.stack([verts[sel[rings == r]].mean(0) for r in ids])   # (R+2, 3)
        hs = (means - p.a) @ u
        for j in p.regress:
            hj = (joints[j] - p.a) @ u
            off = np.linalg.norm((joints[j] - p.a) - hj * u)
            if off > 1e-9:
                raise StandinError(f"joint {J.JOINT_NAMES[j]} is {off:.3g} m off the axis of {p.name}")
            i = int(np.searchsorted(hs, hj)) - 1
            if not 0 <= i < len(hs) - 1:
                raise StandinError(f"joint {J.JOINT_NAMES[j]} lies outside part {p.name}")
            t = (hj - hs[i]) / (hs[i + 1] - hs[i])
            for r, w in ((ids[i], 1.0 - t), (ids[i + 1], t)):
                members = sel[rings == r]
                Jr[j, members] += w / len(members)
    missing = [J.JOINT_NAMES[j] for j in range(J.NUM_JOINTS) if Jr[j].sum() < 0.5]
    if missing:
        raise StandinError(f"no regressor for joints {missing}")
    return Jr


def _shape_dirs(verts: np.ndarray, part_of: np.ndarray, parts: list[_Part],
                joints: np.ndarray, floor_y: float, prop: Proportions) -> np.ndarray:
    """(V, 3, 20) per-unit-beta displacements; see SHAPE_DIRECTIONS."""
    V = len(verts)
    D = np.zeros((V, 3, NUM_SHAPE_DIRS + NUM_EXPRESSION_DIRS))
    s = prop.stature / 1.70
    x, y, z = verts[:, 0], verts[:, 1], verts[:, 2]
    hgt = y - floor_y                                       # height above the floor
    sgn = np.sign(x)
    jp = lambda name: joints[J.JOINT_INDEX[name]]  # noqa: E731
    # radial offset of every vertex from its own part's axis
    radial = np.zeros_like(verts)
    girth_kind = np.empty(V, dtype=object)
    for k, p in enumerate(parts):
        sel = part_of == k
        u = p.axis()
        rel = verts[sel] - p.a
        radial[sel] = rel - (rel @ u)[:, None] * u
        girth_kind[sel] = p.girth
    torso_limb = np.isin(girth_kind, ["torso", "limb"])
    limb = girth_kind == "limb"
    # 0 stature
    D[:, 1, 0] = 0.07 * hgt / prop.stature
    # 1 girth
    D[:, :, 1] = radial * np.where(torso_limb, 0.10, 0.03)[:, None]
    # 2 shoulder breadth: arms shift outwards, chest widens
    arm = np.abs(x) > jp("left_collar")[0] + 0.03 * s
    upper = hgt > jp("spine3")[1] - floor_y
    D[:, 0, 2] = np.where(arm & upper, 0.02 * sgn, 0.0) + np.where(
        upper & ~arm, 0.05 * x, 0.0)
    # 3 leg length: stretch below the hips, shift everything above
    hip_h = jp("left_hip")[1] - floor_y
    D[:, 1, 3] = 0.04 * np.clip(hgt / hip_h, 0.0, 1.0)
    # 4 belly: forward bulge of the front of the abdomen
    navel_h = jp("spine1")[1] - floor_y
    front = np.clip(z / (0.11 * s), 0.0, None) * (np.abs(x) < 0.16 * s)
    D[:, 2, 4] = 0.03 * front * np.exp(-((hgt - navel_h) / (0.12 * s)) ** 2) * np.isin(
        girth_kind, ["torso"])
    # 5 arm length: stretch from the shoulder outwards
    sh_x, wr_x = jp("left_shoulder")[0], jp("left_wrist")[0]
    D[:, 0, 5] = 0.04 * sgn * np.clip((np.abs(x) - sh_x) / (wr_x - sh_x), 0.0, 1.0) * upper
    # 6 hip width
    legs = hgt < jp("spine1")[1] - floor_y
    D[:, 0, 6] = 0.08 * x * legs
    # 7 head size
    head_c = _head_geometry(prop)[0] + np.array([0.0, floor_y, 0.0])
    head = girth_kind == "head"
    D[:, :, 7] = 0.08 * (verts - head_c) * head[:, None]
    # 8 torso length: shift up from the pelvis to the neck
    pel_h, neck_h = jp("pelvis")[1] - floor_y, jp("neck")[1] - floor_y
    D[:, 1, 8] = 0.04 * np.clip((hgt - pel_h) / (neck_h - pel_h), 0.0, 1.0)
    # 9 limb thickness
    D[:, :, 9] = radial * np.where(limb, 0.08, 0.0)[:, None]
    return D


# ---------------------------------------------------------------------------
# hands
# ---------------------------------------------------------------------------
def hand_basis(side: str) -> tuple[np.ndarray, np.ndarray]:
    """``(components (45, 45) orthonormal rows, mean (45,))`` for 'left'/'right'.

    Row 0 curls all fingers, 1 opposes the thumb, 2 spreads the fingers,
    3 curls the index more than the pinky; the rest complete an orthonormal
    basis (deterministic).  The right hand is the mirror image of the left:
    rotation vectors (x, y, z) -> (x, -y, -z).
    """
    F, K = J.NUM_FINGERS, J.JOINTS_PER_FINGER
    curl = np.zeros((F, K, 3))
    curl[:4, :, 2] = -1.0                 # fingers lie along +x, palm down: curl about -z
    curl[4, :, 1] = -0.6                  # thumb: bends across the palm
    curl[4, :, 2] = -0.4
    thumb = np.zeros((F, K, 3))
    thumb[4, 0, 1] = -1.0
    thumb[4, 1:, 2] = -0.7
    spread = np.zeros((F, K, 3))
    spread[:4, 0, 1] = np.array([1.0, 0.3, -1.0, -0.4])   # index, middle, pinky, ring about y
    grad = np.zeros((F, K, 3))
    grad[:4, :, 2] = -np.array([1.0, 0.3, -1.0, -0.3])[:, None]
    rng = np.random.default_rng(20190601)
    first = np.stack([curl.ravel(), thumb.ravel(), spread.ravel(), grad.ravel()])
    raw = np.concatenate([first, rng.standard_normal((45 - len(first), 45))])
    q, r = np.linalg.qr(raw.T)            # columns orthonormal, same span order
    comps = (q * np.sign(np.diag(r))).T   # (45, 45) rows
    mean = 0.15 * curl.ravel() / np.abs(curl.ravel()).max()
    if side == "right":
        m = np.tile([1.0, -1.0, -1.0], J.NUM_HAND_JOINTS)
        return comps * m, mean * m
    if side != "left":
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    return comps, mean


# ---------------------------------------------------------------------------
# assembly
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Standin:
    """A built stand-in model: the SMPL-X arrays plus construction facts."""

    arrays: dict           # the keys written to SMPLX_<GENDER>.npz
    part_names: tuple      # name of every part ("L_thigh", "C_head", ...)
    part_of_vertex: np.ndarray  # (V,) index into part_names
    joints: np.ndarray     # (55, 3) rest joints, SMPL-X frame
    floor_y: float         # template y of the floor under the rest body


def _keypoint_construction_ids(parts, part_of, verts) -> dict[str, int]:
    """Construction index of every smplx keypoint vertex."""
    names = [f"{p.side}_{p.name}" for p in parts]

    def part_sel(name):
        return np.nonzero(part_of == names.index(name))[0]

    out = {}
    for side, lr, big in (("L", "l", "L"), ("R", "r", "R")):
        sgn = 1.0 if side == "L" else -1.0
        for f in J.FINGER_NAMES:
            sel = part_sel(f"{side}_{f}3")
            out[lr + f] = int(sel[-1])              # end pole = fingertip
        sel = part_sel(f"{side}_eye")
        out[lr + "eye"] = int(sel[-1])              # front pole of the eyeball
        sel = part_sel(f"{side}_ear")
        out[lr + "ear"] = int(sel[-1])              # outer pole
        toes = part_sel(f"{side}_toes")
        v = verts[toes]
        front = v[:, 2] > np.quantile(v[:, 2], 0.8)
        cand = toes[front]
        out[big + "BigToe"] = int(cand[np.argmin(sgn * verts[cand, 0])])     # medial
        out[big + "SmallToe"] = int(cand[np.argmax(sgn * verts[cand, 0])])   # lateral
        foot = part_sel(f"{side}_foot")
        v = verts[foot]
        out[big + "Heel"] = int(foot[np.argmin(v[:, 2] + 0.5 * (v[:, 1] - v[:, 1].min()))])
    out["nose"] = int(part_sel("C_nose")[-1])
    return out


def build_standin(gender: str = "neutral") -> Standin:
    """Build the stand-in arrays for ``gender`` ('neutral', 'male', 'female')."""
    if gender not in PROPORTIONS:
        raise ValueError(f"gender must be one of {GENDERS}, got {gender!r}")
    prop = PROPORTIONS[gender]
    joints, tips, floor_y = rest_joints(prop)
    parts = _all_parts(prop, joints, tips, floor_y, _fill_resolution())
    vs, fs, part_of, ring_of = [], [], [], []
    offset = 0
    for k, p in enumerate(parts):
        v, f, r = _tube(p)
        vs.append(v)
        fs.append(f + offset)
        part_of.append(np.full(len(v), k))
        ring_of.append(r)
        offset += len(v)
    verts = np.concatenate(vs)
    faces = np.concatenate(fs)
    part_of = np.concatenate(part_of)
    ring_of = np.concatenate(ring_of)
    if len(verts) != NUM_VERTICES:
        raise StandinError(f"built {len(verts)} vertices instead of {NUM_VERTICES}")

    W = _skinning_weights(verts, part_of, parts, joints)
    Jr = _joint_regressor(verts, part_of, ring_of, parts, joints)
    D = _shape_dirs(verts, part_of, parts, joints, floor_y, prop)

    # permutation: put smplx's hard-coded keypoint ids on the matching vertices
    kp = _keypoint_construction_ids(parts, part_of, verts)
    new_to_old = np.full(NUM_VERTICES, -1)
    for name, vid in SMPLX_KEYPOINT_VERTEX_IDS.items():
        new_to_old[vid] = kp[name]
    taken = np.zeros(NUM_VERTICES, bool)
    taken[new_to_old[new_to_old >= 0]] = True
    new_to_old[new_to_old < 0] = np.nonzero(~taken)[0]
    old_to_new = np.empty(NUM_VERTICES, int)
    old_to_new[new_to_old] = np.arange(NUM_VERTICES)

    verts, W, D = verts[new_to_old], W[new_to_old], D[new_to_old]
    Jr = Jr[:, new_to_old]
    part_of = part_of[new_to_old]
    faces = old_to_new[faces]

    # 51 landmarks: head faces with the most forward centroids, sorted by id
    names = tuple(f"{p.side}_{p.name}" for p in parts)
    head_faces = np.nonzero(np.all(part_of[faces] == names.index("C_head"), axis=1))[0]
    cz = verts[faces[head_faces]].mean(1)[:, 2]
    lmk = np.sort(head_faces[np.argsort(-cz, kind="stable")[:NUM_LANDMARKS]])

    hl, ml = hand_basis("left")
    hr, mr = hand_basis("right")
    f32 = np.float32
    arrays = {
        "v_template": verts.astype(f32),
        "f": faces.astype(np.uint32),
        "J_regressor": Jr.astype(f32),
        "weights": W.astype(f32),
        "kintree_table": J.kintree_table(),
        "shapedirs": D.astype(f32),
        "posedirs": np.zeros((NUM_VERTICES, 3, J.POSEDIRS_DIM), f32),
        "hands_componentsl": hl.astype(f32),
        "hands_componentsr": hr.astype(f32),
        "hands_meanl": ml.astype(f32),
        "hands_meanr": mr.astype(f32),
        "lmk_faces_idx": lmk.astype(np.int64),
        "lmk_bary_coords": np.full((NUM_LANDMARKS, 3), 1.0 / 3.0, f32),
        "standin_version": np.array(STANDIN_VERSION),
        "standin_part_of_vertex": part_of.astype(np.int16),
        "standin_part_names": np.array(names),
    }
    return Standin(arrays=arrays, part_names=names, part_of_vertex=part_of,
                   joints=joints, floor_y=floor_y)


# ---------------------------------------------------------------------------
# cache
# ---------------------------------------------------------------------------
def cache_root() -> Path:
    """``$DEMOS_ROS_CACHE`` or ``~/.cache/demos_ros``."""
    env = os.environ.get("DEMOS_ROS_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "demos_ros"


def standin_model_dir() -> Path:
    """The model directory holding the generated ``smplx/SMPLX_*.npz``."""
    return cache_root() / "body_models"


def model_file_name(gender: str) -> str:
    return f"SMPLX_{gender.upper()}.npz"


def write_standin(model_dir: os.PathLike | str, genders=GENDERS) -> list[Path]:
    """Write ``<model_dir>/smplx/SMPLX_<GENDER>.npz`` atomically; return the paths."""
    out_dir = Path(model_dir) / "smplx"
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for g in genders:
        target = out_dir / model_file_name(g)
        st = build_standin(g)
        fd, tmp = tempfile.mkstemp(prefix=target.stem + ".", suffix=".npz", dir=out_dir)
        os.close(fd)
        try:
            np.savez_compressed(tmp, **st.arrays)
            os.replace(tmp, target)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        paths.append(target)
    return paths


def file_standin_version(path: os.PathLike | str) -> int | None:
    """The stand-in version stored in a model file, None for other files."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if "standin_version" in data.files:
                return int(data["standin_version"])
    except (OSError, ValueError):
        return None
    return None


def ensure_standin(model_dir: os.PathLike | str | None = None) -> Path:
    """Generate the stand-in files unless current ones exist; return the model dir."""
    model_dir = Path(model_dir) if model_dir is not None else standin_model_dir()
    stale = [g for g in GENDERS
             if file_standin_version(model_dir / "smplx" / model_file_name(g)) != STANDIN_VERSION]
    if stale:
        log.info("generating the stand-in SMPL-X model (%s) in %s", ", ".join(stale), model_dir)
        try:
            write_standin(model_dir, stale)
        except OSError as exc:
            raise StandinError(
                f"cannot write the stand-in body model to {model_dir}: {exc}; "
                "set DEMOS_ROS_CACHE to a writable directory") from exc
    return model_dir
