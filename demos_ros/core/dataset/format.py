"""On-disk format of the unified sample dataset (paper §4.1), version 1.

A *sample* is what GoalNet, RouteNet and PoseNet train on: at a starting frame
T of a motion, the current body, the goal it walks towards and the next
k = 60 frames (2 s at 30 FPS) of route and pose with anchor states and phases.
Starting frames are taken every ``stride`` = 5 frames; the train/test split is
made by scene.  Because windows that start 5 frames apart share 55 of their 60
future frames, the dataset stores every motion frame once and each sample as a
row that points at its current frame; a reader cuts the window
``frames[f : f + k + 1]`` (current frame + k future frames) out of the
memory-mapped frame arrays, so a sample costs a few hundred bytes on disk
instead of ~30 KB.

Directory layout::

    DIR/
      index.json                 # what a reader needs (format, counts, scenes, shards)
      manifest.json              # how it was made (seed, config, versions, timings, counts)
      scenes/<scene_id>/scene.json   # scene description (demos_ros.core.world.scene.Scene)
      scenes/<scene_id>/cloud.npy    # (N, 3) float32 down-sampled scan cloud of the scene
      train/shard_00000/*.npy    # shards of one split each
      test/shard_00000/*.npy

Every array is a plain ``.npy`` file (no pickle) with a fixed dtype, opened
with ``np.load(path, mmap_mode="r")``.  All positions are in the scene's world
frame, REP-103: metres, z up, the room floor at z = 0.  Orientations are the
body root (pelvis) orientation in the world as the 6-D representation of Zhou
et al. (the first two columns of the rotation matrix, ``r6 = [R[:,0], R[:,1]]``
flattened column after column, see ``demos_ros.core.rotations``); the body's
own frame is x forward, y left, z up (``demos_ros.core.body.model``).

Frame arrays (F frames of all motions of the shard, motion after motion):

========================  ===========  =======  ===========================================
name                      shape        dtype    meaning
========================  ===========  =======  ===========================================
frame_t                   (F, 3)       float32  t: world position of the pelvis joint, m
frame_r6                  (F, 6)       float32  r: world root orientation, 6-D
frame_body_pose           (F, 21, 3)   float32  body pose of SMPL-X joints 1..21, axis-angle
                                                (rad) in the parent joint's frame
frame_body_latent         (F, 32)      float32  theta_p: pose-prior (VPoser) latent of
                                                frame_body_pose; only when index.json says
                                                ``has_latent`` (a prior was available)
frame_hand_pca            (F, 2, 12)   float32  theta_h: hand PCA coefficients [left, right]
                                                of the body model's hand basis
                                                (theta_h in R^24 = reshape(24))
frame_state               (F,)         int8     anchor state: 0 idle, 1 locomotion, 2 sitting,
                                                3 lying (demos_ros.core.states.AnchorState);
                                                -1 invalid frames are stored but no sample
                                                window ever contains one
frame_phase               (F,)         float32  locomotion phase in [0, 1), 0 outside
                                                locomotion
frame_omega               (F,)         float32  omega: phase step per frame (cycles/frame)
========================  ===========  =======  ===========================================

Motion arrays (Mo motions of the shard):

========================  ===========  =======  ===========================================
motion_scene              (Mo,)        int32    index into index.json ``scenes``
motion_first_frame        (Mo,)        int64    row of the motion's frame 0 in frame_*
motion_num_frames         (Mo,)        int32    frames of the motion
motion_betas              (Mo, 10)     float32  beta: body shape, one per motion
motion_kind               (Mo,)        int8     index into index.json ``motion_kinds``
========================  ===========  =======  ===========================================

Sample arrays (S samples of the shard):

========================  ===========  =======  ===========================================
sample_motion             (S,)         int32    shard-local motion row
sample_frame              (S,)         int64    frame_* row of the current frame T; the
                                                future is rows T+1 .. T+k of the same motion
sample_start              (S,)         int32    T as a frame number inside its motion
                                                (a multiple of ``stride``)
sample_goal_t             (S, 3)       float32  t_G: goal pelvis position, world, m
sample_goal_r6            (S, 6)       float32  r_G: goal root orientation, 6-D
sample_goal_state         (S,)         int8     anchor state of the goal frame
sample_sap                (S, 36, 18)  float32  SAP angular depth (m) at the current body,
                                                only when ``has_perception``
sample_sap_mask           (S, 36, 18)  bool     True where a point fell in the bin
sample_bep                (S, 41, 41)  float32  BEP elevation (m)
sample_bep_mask           (S, 41, 41)  bool     True where a point fell in the bin
========================  ===========  =======  ===========================================

The goal of a sample is the body at the frame the motion record names as the
goal of the current frame (``MotionRecord.goals``).  For the motion generator's
records that is the first frame of the next rest segment (idle, sit_idle,
lie_idle) of at least 1 s that starts after the current frame: standing before
a walk aims at where the walk ends, walking towards a bed aims at lying on it
(``demos_ros.core.record.segment_goal_frames``).  Records without named segments use
the arrival at the next rest after it: the first frame of the next run of >= 10
frames in which the pelvis is slower than 0.1 m/s in an idle, sitting or lying
state (a standing spot, a seat, a bed); the motion's last frame when no rest
follows (``demos_ros.core.record.rest_goal_frames``).  A goal never lies on an invalid
frame: it falls back to the last valid frame before it.  Perception maps
follow ``demos_ros.core.perception`` (SAP bins [longitude from the heading,
latitude], BEP bins [forward, left]) and are computed on the scene's stored
cloud at the current pelvis and heading.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.constants import BODY_LATENT_DIM, NUM_BETAS, NUM_BODY_JOINTS, NUM_HAND_PCA, ROT6D_DIM
from demos_ros.core.record import MOTION_KINDS  # noqa: F401  (index = motion_kind code)

FORMAT_NAME = "demos_ros.dataset"
FORMAT_VERSION = 1
INDEX_FILE = "index.json"
MANIFEST_FILE = "manifest.json"
SCENES_DIR = "scenes"
SPLITS = ("train", "test")



class DatasetFormatError(ValueError):
    """A dataset directory or array does not match the documented format."""


@dataclass(frozen=True)
class ArraySpec:
    """One stored array: name, shape after the leading count axis, dtype, meaning."""

    name: str
    tail: tuple[int, ...]      # shape after the first (count) axis
    dtype: str
    optional: str = ""         # "" always present, else the index.json flag that enables it
    doc: str = ""


FRAME_ARRAYS = (
    ArraySpec("frame_t", (3,), "float32", doc="world pelvis position, m"),
    ArraySpec("frame_r6", (ROT6D_DIM,), "float32", doc="world root orientation, 6-D"),
    ArraySpec("frame_body_pose", (NUM_BODY_JOINTS, 3), "float32", doc="body pose, axis-angle, rad"),
    ArraySpec("frame_body_latent", (BODY_LATENT_DIM,), "float32", "has_latent", "theta_p pose-prior latent"),
    ArraySpec("frame_hand_pca", (2, NUM_HAND_PCA), "float32", doc="theta_h hand PCA [left, right]"),
    ArraySpec("frame_state", (), "int8", doc="anchor state (AnchorState)"),
    ArraySpec("frame_phase", (), "float32", doc="locomotion phase in [0, 1)"),
    ArraySpec("frame_omega", (), "float32", doc="phase step per frame"),
)
MOTION_ARRAYS = (
    ArraySpec("motion_scene", (), "int32", doc="scene index"),
    ArraySpec("motion_first_frame", (), "int64", doc="first frame row"),
    ArraySpec("motion_num_frames", (), "int32", doc="frame count"),
    ArraySpec("motion_betas", (NUM_BETAS,), "float32", doc="body shape beta"),
    ArraySpec("motion_kind", (), "int8", doc="motion kind code"),
)
SAMPLE_ARRAYS = (
    ArraySpec("sample_motion", (), "int32", doc="shard-local motion row"),
    ArraySpec("sample_frame", (), "int64", doc="frame row of the current frame"),
    ArraySpec("sample_start", (), "int32", doc="current frame number in its motion"),
    ArraySpec("sample_goal_t", (3,), "float32", doc="goal pelvis position, m"),
    ArraySpec("sample_goal_r6", (ROT6D_DIM,), "float32", doc="goal root orientation, 6-D"),
    ArraySpec("sample_goal_state", (), "int8", doc="goal anchor state"),
    ArraySpec("sample_sap", (36, 18), "float32", "has_perception", "SAP angular depth, m"),
    ArraySpec("sample_sap_mask", (36, 18), "bool", "has_perception", "SAP bin seen"),
    ArraySpec("sample_bep", (41, 41), "float32", "has_perception", "BEP elevation, m"),
    ArraySpec("sample_bep_mask", (41, 41), "bool", "has_perception", "BEP bin seen"),
)
ALL_ARRAYS = FRAME_ARRAYS + MOTION_ARRAYS + SAMPLE_ARRAYS
ARRAY_BY_NAME = {a.name: a for a in ALL_ARRAYS}


def enabled_arrays(specs: tuple[ArraySpec, ...], flags: dict) -> list[ArraySpec]:
    """The specs stored in a dataset whose index.json has these flags."""
    return [s for s in specs if not s.optional or flags.get(s.optional, False)]


def perception_tails(L1: int, L2: int, M: int) -> dict[str, tuple[int, ...]]:
    """Shapes of the perception arrays for a perception configuration."""
    return {"sample_sap": (L1, L2), "sample_sap_mask": (L1, L2),
            "sample_bep": (M, M), "sample_bep_mask": (M, M)}


def check_array(spec: ArraySpec, arr: np.ndarray, count: int | None, where: str,
                tail: tuple[int, ...] | None = None) -> None:
    """Raise :class:`DatasetFormatError` unless ``arr`` has the spec's dtype and shape."""
    want_tail = spec.tail if tail is None else tail
    if arr.dtype != np.dtype(spec.dtype):
        raise DatasetFormatError(f"{where}/{spec.name}.npy: dtype {arr.dtype}, expected {spec.dtype}; "
                                 "regenerate the dataset with this version of demos_ros")
    if tuple(arr.shape[1:]) != tuple(want_tail) or (count is not None and arr.shape[0] != count):
        want = ("N" if count is None else str(count),) + tuple(str(v) for v in want_tail)
        raise DatasetFormatError(f"{where}/{spec.name}.npy: shape {arr.shape}, expected ({', '.join(want)}); "
                                 "the shard is truncated or was written by another format version")
