"""Anchor part vertex sets: the recorded SMPL-X table and the stand-in's own."""
import pickle

import numpy as np
import pytest
import smplx.vertex_ids
import torch

from demos_ros.core.body import parts as P
from demos_ros.core.body import standin as S
from demos_ros.core.body.model import BodyModel, BodyModelConfig, BodyParams

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def bm():
    return BodyModel.from_config(BodyModelConfig())


@pytest.fixture(scope="module")
def rest(bm):
    h = bm.rest_pelvis_height()
    return bm(BodyParams(t=[[0.0, 0.0, h]], r=np.eye(3)[None])).numpy()


def test_recorded_smplx_segments_agree_with_smplx_keypoint_ids():
    seg = P.smplx_segments()
    for k, ids in seg.items():
        assert len(ids) > 50 and ids.min() >= 0 and ids.max() < 10475, k
    kp = smplx.vertex_ids.vertex_ids["smplx"]
    # independent facts from the smplx package: its keypoints lie in the named segments
    assert kp["LHeel"] in seg["leftFoot"] and kp["RHeel"] in seg["rightFoot"]
    for toe in ("BigToe", "SmallToe"):
        assert kp["L" + toe] in seg["leftToeBase"] and kp["R" + toe] in seg["rightToeBase"]
    hands = {s: np.union1d(seg[f"{s}Hand"], seg[f"{s}HandIndex1"]) for s in ("left", "right")}
    for f in ("thumb", "index", "middle", "ring", "pinky"):
        assert kp["l" + f] in hands["left"] and kp["r" + f] in hands["right"]
    assert kp["lindex"] in seg["leftHandIndex1"] and kp["rpinky"] in seg["rightHandIndex1"]
    assert not np.intersect1d(seg["leftFoot"], seg["rightFoot"]).size
    assert not np.intersect1d(seg["leftHand"], seg["rightHand"]).size


def test_decode_ranges():
    np.testing.assert_array_equal(P.decode_ranges("1-3 7 9-10"), [1, 2, 3, 7, 9, 10])


def test_standin_parts_sit_where_the_anchors_are(bm, rest):
    ids = P.part_vertex_ids(bm)
    assert tuple(ids) == P.PART_NAMES
    v = rest["vertices"][0]                       # world: x forward, y left, z up
    j = rest["joints"][0]
    for k, a in ids.items():
        assert len(a) > 20, k
    for side, sgn in (("left", 1), ("right", -1)):
        foot = v[ids[f"{side}_foot"]]
        assert foot[:, 2].min() < 1e-4 and foot[:, 2].max() < 0.12       # on the floor
        assert np.all(sgn * foot[:, 1] > 0.03)
        assert v[ids[f"{side}_heel"], 0].mean() < v[ids[f"{side}_toe"], 0].mean() - 0.1
        assert set(ids[f"{side}_heel"]) <= set(ids[f"{side}_foot"])
        hand = v[ids[f"{side}_hand"]]
        assert np.all(sgn * hand[:, 1] > 0.6)                           # beyond the wrist
    glut = v[ids["gluteus"]]
    assert np.all(glut[:, 0] < j[0, 0]) and np.all(glut[:, 2] < j[0, 2])  # behind, below pelvis
    back = v[ids["back"]]
    assert np.all(back[:, 0] < 0.0) and back[:, 2].min() > j[0, 2] - 0.1
    # mirror symmetry of the two sides
    flip = np.array([1.0, -1.0, 1.0])
    for a, b in (("left_foot", "right_foot"), ("left_hand", "right_hand"), ("left_heel", "right_heel")):
        np.testing.assert_allclose(np.sort(v[ids[a]] * flip, axis=0), np.sort(v[ids[b]], axis=0),
                                   atol=1e-5)
    np.testing.assert_allclose(v[ids["gluteus"], 1].mean(), 0.0, atol=1e-4)


def test_non_standin_file_gets_the_smplx_table(tmp_path):
    S.write_standin(tmp_path, ["neutral"])
    data = dict(np.load(tmp_path / "smplx" / "SMPLX_NEUTRAL.npz"))
    for k in [k for k in data if k.startswith("standin_")]:
        del data[k]
    with open(tmp_path / "smplx" / "SMPLX_NEUTRAL.pkl", "wb") as fh:
        pickle.dump(data, fh)
    (tmp_path / "smplx" / "SMPLX_NEUTRAL.npz").unlink()
    m = BodyModel.from_config(BodyModelConfig(model_dir=str(tmp_path)))
    assert not m.is_standin
    ids = P.part_vertex_ids(m)
    seg = P.smplx_segments()
    np.testing.assert_array_equal(ids["left_toe"], seg["leftToeBase"])
    np.testing.assert_array_equal(ids["left_hand"], np.union1d(seg["leftHand"], seg["leftHandIndex1"]))
    assert set(ids["gluteus"]) <= set(seg["hips"])


def test_the_table_comes_from_the_model_passed_in(bm):
    # no module-level table read from config/body_model.yaml behind the caller's back
    with pytest.raises(AttributeError):
        P.PART_VERTEX_IDS
    a, b = P.part_vertex_ids(bm), P.part_vertex_ids(bm)
    assert a.keys() == b.keys() and a["gluteus"] is not b["gluteus"]    # fresh copies per call
    a["gluteus"][:] = -1
    assert (P.part_vertex_ids(bm)["gluteus"] >= 0).all()
