"""SMPL-X joint table: names, kinematic tree and derived counts."""
import numpy as np
import smplx.joint_names

from demos_ros.core.body import joints as J


def test_counts_derive_from_each_other():
    assert J.NUM_JOINTS == 55
    assert J.NUM_JOINTS == 1 + J.NUM_BODY_JOINTS + J.NUM_FACE_JOINTS + 2 * J.NUM_HAND_JOINTS
    assert (J.NUM_BODY_JOINTS, J.NUM_HAND_JOINTS, J.NUM_FACE_JOINTS) == (21, 15, 3)
    assert J.POSEDIRS_DIM == 486
    assert len(J.JOINT_NAMES) == len(J.PARENTS) == J.NUM_JOINTS
    assert len(set(J.JOINT_NAMES)) == J.NUM_JOINTS


def test_names_match_smplx_package_order():
    assert list(J.JOINT_NAMES) == list(smplx.joint_names.JOINT_NAMES[:55])


def test_tree_is_rooted_and_topologically_ordered():
    assert J.PARENTS[0] == -1
    assert all(0 <= p < i for i, p in enumerate(J.PARENTS) if i > 0)
    assert J.chain_to_root(J.JOINT_INDEX["left_index3"]) == tuple(
        J.JOINT_INDEX[n] for n in ("left_index3", "left_index2", "left_index1", "left_wrist",
                                   "left_elbow", "left_shoulder", "left_collar", "spine3",
                                   "spine2", "spine1", "pelvis"))
    assert J.PARENTS[J.JAW] == J.JOINT_INDEX["head"]
    for f in range(J.NUM_FINGERS):
        for start, wrist in ((J.LEFT_HAND_START, "left_wrist"), (J.RIGHT_HAND_START, "right_wrist")):
            assert J.PARENTS[start + 3 * f] == J.JOINT_INDEX[wrist]


def test_kintree_table_layout():
    k = J.kintree_table()
    assert k.shape == (2, 55)
    np.testing.assert_array_equal(k[1], np.arange(55))
    np.testing.assert_array_equal(k[0], J.PARENTS)


def test_mirror_is_an_involution_that_swaps_sides():
    for i, m in enumerate(J.MIRROR):
        assert J.MIRROR[m] == i
        a, b = J.JOINT_NAMES[i], J.JOINT_NAMES[m]
        if "left" in a:
            assert b == a.replace("left", "right")
        elif "right" not in a:
            assert m == i
        # the mirror of a parent is the parent of the mirror
        if i:
            assert J.PARENTS[m] == J.MIRROR[J.PARENTS[i]]
