"""World-frame SMPL-X body layer on the stand-in model: anatomy, mapping, loading paths."""
import pickle

import numpy as np
import pytest
import smplx
import torch
from scipy.spatial import cKDTree

from demos_ros.core import rotations
from demos_ros.core.body import joints as J
from demos_ros.core.body import standin as S
from demos_ros.core.body.model import (R_WORLD_FROM_SMPLX, BodyModel, BodyModelConfig,
                                       BodyModelError, BodyParams)
from demos_ros.core.config import ConfigError, load_section

torch.set_num_threads(1)
IDX = J.JOINT_INDEX
# order of the smplx extra joints after the 55: face (5), feet (6), fingertips (10)
EXTRA = ("nose", "reye", "leye", "rear", "lear", "LBigToe", "LSmallToe", "LHeel",
         "RBigToe", "RSmallToe", "RHeel") + tuple(
    s + f for s in "lr" for f in ("thumb", "index", "middle", "ring", "pinky"))


@pytest.fixture(scope="module")
def bm():
    return BodyModel.build(BodyModelConfig())   # stand-in, generated once into the cache


@pytest.fixture(scope="module")
def h0(bm):
    return bm.rest_pelvis_height()


def _pose(**joint_aa):
    p = np.zeros((1, 21, 3))
    for name, aa in joint_aa.items():
        p[0, IDX[name] - 1] = aa
    return p


def _fw(bm, h0, body_pose=None, betas=None, hand_pose=None, r=None, t=None):
    t = np.array([[0.0, 0.0, h0]]) if t is None else t
    r = np.eye(3)[None] if r is None else r
    return bm(BodyParams(t=t, r=r, betas=betas, body_pose=body_pose, hand_pose=hand_pose)).numpy()


def test_loads_through_smplx_with_10475_vertices(bm):
    assert bm.is_standin
    assert isinstance(bm.layer(1), smplx.SMPLX)
    assert bm.num_vertices == 10475
    assert bm.hand_components.shape == (2, 12, 45)
    assert bm.model_file.parent.name == "smplx" and bm.model_file.name == "SMPLX_NEUTRAL.npz"


def test_world_mapping_constant():
    # SMPL-X forward (+z) -> world +x, left (+x) -> +y, up (+y) -> +z
    np.testing.assert_array_equal(R_WORLD_FROM_SMPLX @ [0, 0, 1], [1, 0, 0])
    np.testing.assert_array_equal(R_WORLD_FROM_SMPLX @ [1, 0, 0], [0, 1, 0])
    np.testing.assert_array_equal(R_WORLD_FROM_SMPLX @ [0, 1, 0], [0, 0, 1])


def test_rest_body_stands_on_the_floor_facing_world_x(bm, h0):
    o = _fw(bm, h0)
    v, j = o["vertices"][0], o["joints"][0]
    assert abs(v[:, 2].min()) < 1e-5                       # feet at z = 0
    np.testing.assert_allclose(j[0], [0.0, 0.0, h0], atol=1e-6)  # t is the pelvis
    assert 0.9 <= h0 <= 1.0
    assert j[IDX["left_foot"], 0] > j[IDX["left_ankle"], 0]  # toes point to +x
    assert j[IDX["left_wrist"], 1] > 0.5 > -0.5 > j[IDX["right_wrist"], 1]  # left is +y


def test_anatomy_heights_and_lengths(bm, h0):
    j = _fw(bm, h0)["joints"][0]
    v = _fw(bm, h0)["vertices"][0]
    stature = v[:, 2].max()
    assert 1.65 < stature < 1.75
    assert 0.45 < j[IDX["left_knee"], 2] < 0.55
    assert 1.50 < j[IDX["head"], 2] < 1.62
    seg = lambda a, b: np.linalg.norm(j[IDX[a]] - j[IDX[b]])  # noqa: E731
    assert 0.33 < seg("left_hip", "left_knee") < 0.45
    assert 0.33 < seg("left_knee", "left_ankle") < 0.45
    assert 0.24 < seg("left_shoulder", "left_elbow") < 0.32
    assert 0.2 < seg("left_elbow", "left_wrist") < 0.3
    assert 0.45 < j[IDX["left_hip"], 2] / stature < 0.55       # leg ~0.47-0.5 x stature
    assert 0.19 < seg("left_shoulder", "right_shoulder") / stature < 0.27


def test_left_right_symmetry(bm, h0):
    o = _fw(bm, h0)
    j, v = o["joints"][0], o["vertices"][0]
    flip = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(j[list(J.MIRROR)] * flip, j, atol=1e-5)
    d, _ = cKDTree(v).query(v * flip)
    assert d.max() < 1e-4


def test_keypoints_on_the_right_parts(bm):
    B = 1
    out = bm.forward_smplx(torch.zeros(B, 10), torch.zeros(B, 63), torch.zeros(B, 2, 45))
    j = out.joints[0].numpy()          # SMPL-X frame: y up, z forward, x left
    k = {n: j[55 + i] for i, n in enumerate(EXTRA)}
    head, neck = j[IDX["head"]], j[IDX["neck"]]
    assert k["nose"][2] > head[2] + 0.05 and k["nose"][1] > neck[1]           # front of the head
    for s, sgn in (("l", 1), ("r", -1)):
        assert sgn * k[s + "eye"][0] > 0 and k[s + "eye"][1] > k["nose"][1]
        assert k[s + "eye"][2] > head[2] + 0.05
        assert sgn * k[s + "ear"][0] > 0.06 and abs(k[s + "ear"][2] - head[2]) < 0.05
        wrist = j[IDX[("left" if s == "l" else "right") + "_wrist"]]
        for f in ("thumb", "index", "middle", "ring", "pinky"):
            assert sgn * (k[s + f][0] - wrist[0]) > 0.08                      # beyond the wrist
    for S_, side in (("L", "left"), ("R", "right")):
        ankle = j[IDX[side + "_ankle"]]
        assert k[S_ + "BigToe"][2] > ankle[2] + 0.1        # toes in front of the ankle
        assert k[S_ + "Heel"][2] < ankle[2] - 0.04         # heel behind it
        assert k[S_ + "Heel"][1] < ankle[1] and k[S_ + "BigToe"][1] < ankle[1]
        # big toe medial of the small toe
        assert abs(k[S_ + "BigToe"][0]) < abs(k[S_ + "SmallToe"][0])


def test_elbow_flexion_moves_only_the_left_wrist_forward(bm, h0):
    rest = _fw(bm, h0)
    bent = _fw(bm, h0, body_pose=_pose(left_elbow=(0.0, -1.5, 0.0)))
    d = bent["joints"][0] - rest["joints"][0]
    assert d[IDX["left_wrist"], 0] > 0.2                     # forward (+x)
    assert d[IDX["left_wrist"], 1] < -0.1                    # towards the body
    assert np.abs(d[IDX["right_wrist"]]).max() < 1e-6
    assert np.abs(d[IDX["left_elbow"]]).max() < 1e-6
    dv = np.linalg.norm(bent["vertices"][0] - rest["vertices"][0], axis=1)
    right = rest["vertices"][0][:, 1] < -0.2
    assert dv[right].max() < 1e-6 and dv.max() > 0.2


def test_knee_and_hip_flexion_bend_the_right_way(bm, h0):
    rest = _fw(bm, h0)["joints"][0]
    knee = _fw(bm, h0, body_pose=_pose(left_knee=(1.4, 0.0, 0.0)))["joints"][0]
    assert knee[IDX["left_ankle"], 0] < rest[IDX["left_ankle"], 0] - 0.2     # shin goes back
    hip = _fw(bm, h0, body_pose=_pose(left_hip=(-1.4, 0.0, 0.0)))["joints"][0]
    assert hip[IDX["left_knee"], 0] > rest[IDX["left_knee"], 0] + 0.3       # thigh goes forward
    np.testing.assert_allclose(hip[IDX["right_knee"]], rest[IDX["right_knee"]], atol=1e-6)


def test_bending_keeps_the_mesh_connected_at_the_elbow(bm, h0):
    # blending: upper-arm and forearm surfaces stay close at the joint when it bends
    st_parts = np.load(bm.model_file)["standin_part_of_vertex"]
    names = list(np.load(bm.model_file)["standin_part_names"])
    bent = _fw(bm, h0, body_pose=_pose(left_elbow=(0.0, -1.6, 0.0)))["vertices"][0]
    upper = bent[st_parts == names.index("L_upper_arm")]
    fore = bent[st_parts == names.index("L_forearm")]
    elbow = _fw(bm, h0, body_pose=_pose(left_elbow=(0.0, -1.6, 0.0)))["joints"][0, IDX["left_elbow"]]
    near = fore[np.linalg.norm(fore - elbow, axis=1) < 0.07]
    d, _ = cKDTree(upper).query(near)
    assert d.max() < 0.04


def test_shape_direction_0_changes_height_and_1_girth(bm, h0):
    rest = _fw(bm, h0)["vertices"][0]
    b = np.zeros((1, 10))
    b[0, 0] = 2.0
    tall = bm(BodyParams(t=[[0, 0, bm.rest_pelvis_height(b[0])]], r=np.eye(3)[None], betas=b))
    tall = tall.vertices[0].numpy()
    assert abs(tall[:, 2].min()) < 1e-5
    assert tall[:, 2].max() - rest[:, 2].max() > 0.1
    assert bm.rest_pelvis_height(b[0]) > h0 + 0.05
    b[0] = 0.0
    b[0, 1] = 2.0
    wide = _fw(bm, h0, betas=b)["vertices"][0]
    waist = lambda v: np.ptp(v[np.abs(v[:, 2] - 1.05) < 0.03, 0])  # noqa: E731  depth
    assert waist(wide) > waist(rest) * 1.1
    assert abs(np.ptp(wide[:, 2]) - np.ptp(rest[:, 2])) < 0.02


def test_root_orientation_forms_agree_and_rotate_the_body(bm, h0):
    yaw = np.pi / 2
    R = rotations.matrix_from_yaw(np.array([yaw]))
    t = np.array([[1.0, 2.0, h0]])
    outs = [_fw(bm, h0, r=r, t=t) for r in (R, rotations.matrix_to_rot6d(R),
                                             rotations.matrix_to_axis_angle(R))]
    for o in outs[1:]:
        np.testing.assert_allclose(o["vertices"], outs[0]["vertices"], atol=1e-5)
    j = outs[0]["joints"][0]
    np.testing.assert_allclose(j[0], t[0], atol=1e-6)
    assert j[IDX["left_foot"], 1] > j[IDX["left_ankle"], 1] + 0.05     # now faces +y
    assert j[IDX["left_wrist"], 0] < 0.5                               # left now towards -x


def test_latent_body_pose_goes_through_the_prior(bm, h0):
    aa = _pose(left_elbow=(0.0, -1.0, 0.0), right_knee=(0.8, 0.0, 0.0))

    class Prior:
        def decode(self, z):
            assert z.shape == (1, 32)
            return torch.as_tensor(aa, dtype=z.dtype)

    class DictPrior:
        def decode(self, z):
            return {"pose_body": torch.as_tensor(aa, dtype=z.dtype)}

    ref = _fw(bm, h0, body_pose=aa)["vertices"]
    for prior in (Prior(), DictPrior()):
        o = bm(BodyParams(t=[[0, 0, h0]], r=np.eye(3)[None], body_pose=np.zeros((1, 32))),
               prior=prior)
        np.testing.assert_allclose(o.vertices.numpy(), ref, atol=1e-6)
    with pytest.raises(BodyModelError, match="prior"):
        bm(BodyParams(t=[[0, 0, h0]], r=np.eye(3)[None], body_pose=np.zeros((1, 32))))


def test_hand_pca_equals_its_axis_angle_and_curls_the_fingers(bm, h0):
    pca = np.zeros((1, 2, 12))
    pca[0, :, 0] = 2.0
    aa = bm.hand_pca_to_axis_angle(torch.as_tensor(pca, dtype=torch.float32))
    assert aa.shape == (1, 2, 15, 3)
    a = _fw(bm, h0, hand_pose=pca)
    b = _fw(bm, h0, hand_pose=aa.numpy())
    np.testing.assert_allclose(a["vertices"], b["vertices"], atol=1e-6)
    np.testing.assert_allclose(bm.hand_axis_angle_to_pca(aa).numpy(), pca, atol=1e-5)
    rest = _fw(bm, h0)["joints"][0]
    for name in ("left_index3", "right_index3", "left_middle3"):
        assert a["joints"][0, IDX[name], 2] < rest[IDX[name], 2] - 0.01   # fingers curl down


def test_batch_60_matches_single_forwards(bm, h0):
    rng = np.random.default_rng(0)
    B = 60
    p = BodyParams(t=rng.normal(size=(B, 3)), r=rng.normal(size=(B, 6)),
                   betas=rng.normal(size=(B, 10)), body_pose=0.3 * rng.normal(size=(B, 21, 3)),
                   hand_pose=rng.normal(size=(B, 2, 12)))
    o = bm(p)
    assert o.joints.shape == (B, 55, 3) and o.vertices.shape == (B, 10475, 3)
    for i in (0, 37):
        one = bm(BodyParams(t=p.t[i:i + 1], r=p.r[i:i + 1], betas=p.betas[i:i + 1],
                            body_pose=p.body_pose[i:i + 1], hand_pose=p.hand_pose[i:i + 1]))
        np.testing.assert_allclose(one.vertices[0].numpy(), o.vertices[i].numpy(), atol=1e-5)


def test_bad_inputs_raise_typed_errors(bm):
    with pytest.raises(BodyModelError, match="r: expected"):
        bm(BodyParams(t=np.zeros((2, 3)), r=np.zeros((2, 4))))
    with pytest.raises(BodyModelError, match="betas"):
        bm(BodyParams(t=np.zeros((1, 3)), r=np.eye(3)[None], betas=np.zeros((1, 7))))
    with pytest.raises(BodyModelError, match="hand_pose"):
        bm(BodyParams(t=np.zeros((1, 3)), r=np.eye(3)[None], hand_pose=np.zeros((1, 2, 6))))


def test_rest_pelvis_height_forms(bm, h0):
    assert isinstance(h0, float)
    hb = bm.rest_pelvis_height(np.zeros((3, 10)))
    assert hb.shape == (3,)
    np.testing.assert_allclose(hb, h0, atol=1e-6)
    ht = bm.rest_pelvis_height(torch.zeros(2, 10))
    assert isinstance(ht, torch.Tensor) and ht.shape == (2,)


def test_config_section_and_validation(tmp_path):
    cfg = load_section(BodyModelConfig, "body_model")
    assert cfg == BodyModelConfig()
    bad = tmp_path / "bad.yaml"
    bad.write_text("body_model:\n  gender: robot\n")
    with pytest.raises(ConfigError, match="gender"):
        load_section(BodyModelConfig, "body_model", paths=[bad])
    bad.write_text("body_model:\n  genders: male\n")
    with pytest.raises(ConfigError, match="unknown"):
        load_section(BodyModelConfig, "body_model", paths=[bad])


def test_model_dir_in_the_real_layout_loads_npz_and_pkl(tmp_path, bm, h0):
    # a model directory laid out like the real SMPL-X download, loaded via config
    S.write_standin(tmp_path / "npz", ["male"])
    data = dict(np.load(tmp_path / "npz" / "smplx" / "SMPLX_MALE.npz"))
    for k in [k for k in data if k.startswith("standin_")]:
        del data[k]                                   # a file with only the SMPL-X keys
    (tmp_path / "pkl" / "smplx").mkdir(parents=True)
    with open(tmp_path / "pkl" / "smplx" / "SMPLX_MALE.pkl", "wb") as fh:
        pickle.dump(data, fh)
    models = []
    for sub in ("npz", "pkl"):
        y = tmp_path / f"{sub}.yaml"
        y.write_text(f"body_model:\n  model_dir: {tmp_path / sub}\n  gender: male\n")
        cfg = load_section(BodyModelConfig, "body_model", paths=[y])
        models.append(BodyModel.build(cfg))
    assert models[0].is_standin and not models[1].is_standin
    assert models[1].model_file.suffix == ".pkl"
    outs = [m(BodyParams(t=[[0, 0, 1.0]], r=np.eye(3)[None],
                         body_pose=_pose(left_knee=(1.0, 0, 0)))).vertices for m in models]
    np.testing.assert_allclose(outs[0].numpy(), outs[1].numpy(), atol=1e-6)
    assert models[0].rest_pelvis_height() > h0          # the male variant is taller
    with pytest.raises(BodyModelError, match="SMPLX_FEMALE"):
        BodyModel.build(BodyModelConfig(model_dir=str(tmp_path / "pkl"), gender="female"))


def test_default_config_generates_the_standin_in_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DEMOS_ROS_CACHE", str(tmp_path))
    m = BodyModel.build(BodyModelConfig(gender="female"))
    assert m.model_file == tmp_path / "body_models" / "smplx" / "SMPLX_FEMALE.npz"
    assert m.is_standin


def test_gradients_reach_every_parameter(bm, h0):
    t = torch.tensor([[0.0, 0.0, h0]], requires_grad=True)
    r = torch.tensor([[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]], requires_grad=True)
    betas = torch.zeros(1, 10, requires_grad=True)
    pose = torch.full((1, 21, 3), 0.1, requires_grad=True)
    hands = torch.full((1, 2, 12), 0.1, requires_grad=True)
    out = bm(BodyParams(t=t, r=r, betas=betas, body_pose=pose, hand_pose=hands))
    (out.vertices[..., 0].sum() + out.joints[..., 2].sum()).backward()
    for name, x in (("t", t), ("r", r), ("betas", betas), ("body_pose", pose), ("hand_pose", hands)):
        assert x.grad is not None and torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0, name
