"""Dataset perception maps are in the frame of the body heading, lying bodies included.

The maps a sample stores (and the maps DemosDataset computes on the fly) are
taken in the frame of ``rotations.body_heading``.  For a body lying on its back
the body's x axis is vertical, so the yaw of that axis says nothing about how
the body lies; the heading must still turn with the body: turning a lying body
and its scene about the vertical through the root turns the heading by the
same angle and leaves the maps unchanged.
"""
import dataclasses

import numpy as np
import pytest

from demos_ros.core import rotations
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import headings, scene_perception
from demos_ros.core.dataset.synthetic import idle_record
from demos_ros.core.dataset.torch_dataset import DemosDataset
from demos_ros.core.dataset.writer import DatasetWriter
from demos_ros.core.perception import PerceptionConfig
from demos_ros.core.states import AnchorState

K = 60
ROOT = np.array([1.0, -0.5, 0.6])        # pelvis of a body lying on a bed
#: no voxel thinning: the voxel grid is world-aligned and would keep other points once turned
PCFG = PerceptionConfig(voxel_size=0.0)
#: blob centres in the heading frame (forward, left, up from the root), each at the centre of
#: a BEV cell (0.2 m grid) and at least 2.5 deg inside its SAP bin, so float rounding of the
#: turned points cannot move a point to another bin
BLOBS = np.array([[1.6, 0.4, -0.442], [-0.8, 1.2, -0.672], [0.6, -2.0, 0.183]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def supine(head_yaw: float) -> np.ndarray:
    """(3, 3) a body lying on its back, head towards ``head_yaw``: x (forward) up, z (head) level."""
    x = np.array([0.0, 0.0, 1.0])
    z = np.array([np.cos(head_yaw), np.sin(head_yaw), 0.0])
    return np.stack([x, np.cross(z, x), z], axis=1)


def scene_around(heading: float, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) float32 small blobs of points at BLOBS in the frame of ``heading`` at ROOT."""
    pts = np.concatenate([c + rng.uniform(-0.025, 0.025, (120, 3)) for c in BLOBS])   # (360, 3)
    return (ROOT + pts @ rot_z(heading).T).astype(np.float32)


def lying_record(R: np.ndarray):
    """A lying body held for K + 1 frames at ROOT: one sample window."""
    rec = idle_record(K + 1, xy=ROOT[:2])
    T = len(rec)
    t = np.tile(ROOT, (T, 1))
    return dataclasses.replace(rec, t=t, r6=np.tile(rotations.matrix_to_rot6d(R), (T, 1)),
                               state=np.full(T, AnchorState.LYING, np.int8))


def test_lying_heading_turns_with_the_body_continuously():
    # a lying body turning about z by 1 deg per frame: the heading turns by 1 deg per frame
    a = np.deg2rad(np.arange(-180.0, 180.0, 1.0))                      # (360,)
    r6 = rotations.matrix_to_rot6d(np.stack([rot_z(v) @ supine(0.3) for v in a]))   # (360, 6)
    h = np.unwrap(headings(r6))
    np.testing.assert_allclose(np.diff(h), np.deg2rad(1.0), atol=1e-9)
    # reclining from sitting (trunk upright) to lying on the back: the heading stays the
    # seated one, frame after frame
    seated_yaw = 0.7
    tilt = np.deg2rad(np.linspace(0.0, 90.0, 91))                       # (91,) recline about body y
    R = np.stack([rotations.matrix_from_yaw(seated_yaw) @ rotations.axis_angle_to_matrix(np.array([0, -b, 0]))
                  for b in tilt])
    np.testing.assert_allclose(headings(rotations.matrix_to_rot6d(R)), seated_yaw, atol=1e-9)


@pytest.mark.parametrize("turn", [0.3, 1.7, -2.4])
def test_lying_sample_maps_turn_with_the_body(turn):
    R = supine(0.3)
    heading = float(headings(rotations.matrix_to_rot6d(R)[None])[0])
    cloud = scene_around(heading, np.random.default_rng(0))
    ds_cfg = DatasetConfig()
    ref = scene_perception(cloud, [lying_record(R)], ds_cfg, PCFG)[0]
    assert ref["sap"].shape == (1, 36, 18) and ref["sap_mask"].sum() == 3 and ref["bep_mask"].sum() == 3
    # the same body and scene, turned about the vertical through the root
    turned_cloud = (ROOT + (cloud - ROOT) @ rot_z(turn).T).astype(np.float32)
    got = scene_perception(turned_cloud, [lying_record(rot_z(turn) @ R)], ds_cfg, PCFG)[0]
    for key in ("sap_mask", "bep_mask"):
        np.testing.assert_array_equal(got[key], ref[key])
    for key in ("sap", "bep"):
        np.testing.assert_allclose(got[key], ref[key], atol=1e-5)


def test_dataset_computes_the_maps_it_stores_for_a_lying_sample(tmp_path):
    """DemosDataset(perception="compute") takes the same heading as the generation."""
    R = rot_z(2.0) @ supine(0.3)
    rec = lying_record(R)
    cloud = scene_around(float(headings(rec.r6[:1])[0]), np.random.default_rng(1))
    stored = scene_perception(cloud, [rec], DatasetConfig(), PCFG)[0]
    w = DatasetWriter(tmp_path / "ds", DatasetConfig(), perception_shape=(PCFG.L1, PCFG.L2, PCFG.M))
    w.add_motion(w.add_scene("room_lying", "room", 0, "train", cloud), rec, stored)
    w.close()
    item = DemosDataset(tmp_path / "ds", "train", perception="compute", perception_cfg=PCFG)[0]
    for key in ("sap_mask", "bep_mask"):
        np.testing.assert_array_equal(item[key].numpy(), stored[key][0])
    for key in ("sap", "bep"):
        np.testing.assert_allclose(item[key].numpy(), stored[key][0], atol=1e-5)
