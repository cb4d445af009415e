"""Procedural stand-in SMPL-X model: arrays smplx needs, geometry, rigging, cache."""
import numpy as np
import pytest
import smplx.vertex_ids

from demos_ros.core.body import joints as J
from demos_ros.core.body import standin as S


@pytest.fixture(scope="module")
def st():
    return S.build_standin("neutral")


def _edges(f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return e


def test_arrays_have_smplx_layout(st):
    a = st.arrays
    V = 10475
    assert a["v_template"].shape == (V, 3)
    assert a["f"].ndim == 2 and a["f"].shape[1] == 3 and a["f"].max() < V
    assert a["J_regressor"].shape == (55, V)
    assert a["weights"].shape == (V, 55)
    assert a["kintree_table"].shape == (2, 55)
    assert a["shapedirs"].shape == (V, 3, 20)
    assert a["posedirs"].shape == (V, 3, 486)
    for side in "lr":
        assert a[f"hands_components{side}"].shape[0] >= 12
        assert a[f"hands_components{side}"].shape[1] == 45
        assert a[f"hands_mean{side}"].shape == (45,)
    F = len(a["f"])
    assert np.all((a["lmk_faces_idx"] >= 0) & (a["lmk_faces_idx"] < F))
    np.testing.assert_allclose(a["lmk_bary_coords"].sum(1), 1.0, atol=1e-6)
    # every vertex is used by a face
    assert len(np.unique(a["f"])) == V


def test_mesh_is_a_union_of_closed_outward_surfaces(st):
    f = st.arrays["f"].astype(np.int64)
    v = st.arrays["v_template"].astype(np.float64)
    e = _edges(f)
    # closed and consistently oriented: every directed edge appears once, its reverse once
    directed = e[:, 0] * 20000 + e[:, 1]
    reverse = e[:, 1] * 20000 + e[:, 0]
    assert len(np.unique(directed)) == len(directed)
    assert np.array_equal(np.sort(directed), np.sort(reverse))
    # outward normals: every part has positive volume
    for k in range(len(st.part_names)):
        fk = f[np.all(st.part_of_vertex[f] == k, axis=1)]
        a, b, c = v[fk[:, 0]], v[fk[:, 1]], v[fk[:, 2]]
        assert np.einsum("ij,ij->i", a, np.cross(b, c)).sum() > 0, st.part_names[k]


def test_deterministic():
    a, b = S.build_standin("female"), S.build_standin("female")
    for k in a.arrays:
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k], err_msg=k)


def test_regressor_reproduces_rest_joints(st):
    Jr = st.arrays["J_regressor"].astype(np.float64)
    v = st.arrays["v_template"].astype(np.float64)
    np.testing.assert_allclose(Jr.sum(1), 1.0, atol=1e-6)
    np.testing.assert_allclose(Jr @ v, st.joints, atol=2e-6)
    assert Jr.min() >= 0


def test_every_joint_is_regressed_from_one_part_of_its_own_limb(st):
    """Each joint comes from the rings of one part, driven by the joint itself or its parent
    (the forearm carries the wrist, the shin the ankle)."""
    Jr = st.arrays["J_regressor"]
    W = st.arrays["weights"]
    for j, name in enumerate(J.JOINT_NAMES):
        parts = np.unique(st.part_of_vertex[Jr[j] > 0])
        assert len(parts) == 1, (name, [st.part_names[p] for p in parts])
        on_part = st.part_of_vertex == parts[0]
        bone = np.bincount(W[on_part].argmax(1), minlength=J.NUM_JOINTS).argmax()   # the part's own bone
        assert bone in (j, J.PARENTS[j]), (name, st.part_names[parts[0]], J.JOINT_NAMES[bone])
        side = st.part_names[parts[0]][0]
        assert side == ("L" if name.startswith("left") else "R" if name.startswith("right") else "C"), name


def test_regressed_joints_follow_shape(st):
    Jr = st.arrays["J_regressor"].astype(np.float64)
    v = st.arrays["v_template"].astype(np.float64)
    d0 = st.arrays["shapedirs"][:, :, 0].astype(np.float64)
    j = Jr @ (v + d0)
    head = J.JOINT_INDEX["head"]
    assert j[head, 1] - st.joints[head, 1] > 0.04      # taller body, higher head
    ankle = J.JOINT_INDEX["left_ankle"]
    assert abs(j[ankle, 1] - st.joints[ankle, 1]) < 0.01  # feet stay near the floor


def test_skinning_weights_blend_at_the_joints(st):
    W = st.arrays["weights"].astype(np.float64)
    v = st.arrays["v_template"].astype(np.float64)
    assert W.min() >= 0
    np.testing.assert_allclose(W.sum(1), 1.0, atol=1e-5)
    for joint, parent in (("left_elbow", "left_shoulder"), ("left_knee", "left_hip"),
                          ("left_shoulder", "left_collar"), ("left_hip", "pelvis")):
        j, p = J.JOINT_INDEX[joint], J.JOINT_INDEX[parent]
        child = J.children(j)[0]
        axis = st.joints[child] - st.joints[j]
        axis /= np.linalg.norm(axis)
        d = (v - st.joints[j]) @ axis                            # signed distance along the limb
        r = np.linalg.norm((v - st.joints[j]) - d[:, None] * axis, axis=1)
        ours = W[:, j] + W[:, p] > 0.9                           # this limb, not its mirror
        near = (np.abs(d) < 0.005) & (r < 0.12) & ours
        assert near.sum() > 10, joint
        # on the joint plane the two bones share the vertices
        share = W[near, j] / (W[near, j] + W[near, p])
        assert np.all((share > 0.15) & (share < 0.85)), joint
        assert 0.3 < share.mean() < 0.7, joint
        # along the limb the child bone's weight rises monotonically from 0 to 1
        bins = np.linspace(-0.08, 0.08, 9)
        ring = (r < 0.12) & ours
        means = [W[ring & (d >= a) & (d < b), j].mean() for a, b in zip(bins[:-1], bins[1:])]
        assert means[0] < 0.2 and means[-1] > 0.8, (joint, means)
        assert np.all(np.diff(means) > -0.05), (joint, means)


def test_keypoint_vertex_ids_lie_on_their_parts(st):
    ids = smplx.vertex_ids.vertex_ids["smplx"]
    assert ids == S.SMPLX_KEYPOINT_VERTEX_IDS
    where = {
        "nose": "C_nose", "leye": "L_eye", "reye": "R_eye", "lear": "L_ear", "rear": "R_ear",
        "LBigToe": "L_toes", "LSmallToe": "L_toes", "RBigToe": "R_toes", "RSmallToe": "R_toes",
        "LHeel": "L_foot", "RHeel": "R_foot",
    }
    for f in J.FINGER_NAMES:
        where["l" + f] = f"L_{f}3"
        where["r" + f] = f"R_{f}3"
    for name, part in where.items():
        assert st.part_names[st.part_of_vertex[ids[name]]] == part, name


def test_hand_bases_are_orthonormal_and_mirrored():
    cl, ml = S.hand_basis("left")
    cr, mr = S.hand_basis("right")
    np.testing.assert_allclose(cl @ cl.T, np.eye(45), atol=1e-10)
    np.testing.assert_allclose(cr @ cr.T, np.eye(45), atol=1e-10)
    flip = np.tile([1.0, -1.0, -1.0], 15)
    np.testing.assert_allclose(cr, cl * flip)
    np.testing.assert_allclose(mr, ml * flip)
    # component 0 curls every finger joint the same way (negative z for the left hand)
    curl = cl[0].reshape(15, 3)
    assert np.all(curl[:12, 2] < 0)


def test_variants_share_topology_and_differ_in_size():
    heights = {}
    base = None
    for g in S.GENDERS:
        a = S.build_standin(g).arrays
        v = a["v_template"]
        heights[g] = np.ptp(v[:, 1])
        if base is None:
            base = a
        else:
            np.testing.assert_array_equal(a["f"], base["f"])
            np.testing.assert_array_equal(a["kintree_table"], base["kintree_table"])
    assert heights["male"] > heights["neutral"] > heights["female"]
    assert 1.6 < heights["female"] and heights["male"] < 1.85


def test_cache_writes_smplx_layout_and_regenerates_stale_files(tmp_path):
    d = S.ensure_standin(tmp_path)
    files = sorted(p.name for p in (d / "smplx").iterdir())
    assert files == ["SMPLX_FEMALE.npz", "SMPLX_MALE.npz", "SMPLX_NEUTRAL.npz"]
    target = d / "smplx" / "SMPLX_MALE.npz"
    np.savez(target, standin_version=np.array(S.STANDIN_VERSION - 1))
    S.ensure_standin(tmp_path)
    assert S.file_standin_version(target) == S.STANDIN_VERSION
    with np.load(target) as data:
        assert data["v_template"].shape == (10475, 3)
