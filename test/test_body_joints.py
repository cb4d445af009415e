"""SMPL-X joint table: names against smplx's own table, the kinematic tree against the
body's anatomy, counts against the constants table."""
import re

import numpy as np
import smplx.joint_names

from demos_ros.core import constants as C
from demos_ros.core.body import joints as J

#: The skeleton as anatomy has it (SMPL-X's tree): each body and face joint and the
#: joint it hangs from, by name.
ANATOMY = {
    "left_hip": "pelvis", "right_hip": "pelvis", "spine1": "pelvis",
    "left_knee": "left_hip", "right_knee": "right_hip", "spine2": "spine1",
    "left_ankle": "left_knee", "right_ankle": "right_knee", "spine3": "spine2",
    "left_foot": "left_ankle", "right_foot": "right_ankle", "neck": "spine3",
    "left_collar": "spine3", "right_collar": "spine3", "head": "neck",
    "left_shoulder": "left_collar", "right_shoulder": "right_collar",
    "left_elbow": "left_shoulder", "right_elbow": "right_shoulder",
    "left_wrist": "left_elbow", "right_wrist": "right_elbow",
    "jaw": "head", "left_eye_smplhf": "head", "right_eye_smplhf": "head",
}
FINGER_JOINT = re.compile(r"^(left|right)_(index|middle|pinky|ring|thumb)([1-3])$")


def name_of(i):
    return J.JOINT_NAMES[i]


def test_names_are_smplx_own_table():
    assert list(J.JOINT_NAMES) == list(smplx.joint_names.JOINT_NAMES[:C.NUM_JOINTS])
    assert J.JOINT_INDEX == {n: i for i, n in enumerate(smplx.joint_names.JOINT_NAMES[:C.NUM_JOINTS])}


def test_index_constants_point_at_the_named_joints():
    smplx_index = {n: i for i, n in enumerate(smplx.joint_names.JOINT_NAMES)}
    assert J.ROOT == smplx_index["pelvis"]
    assert J.JAW == smplx_index["jaw"]
    assert (J.LEFT_EYE, J.RIGHT_EYE) == (smplx_index["left_eye_smplhf"], smplx_index["right_eye_smplhf"])
    assert J.LEFT_HAND_START == smplx_index["left_index1"]
    assert J.RIGHT_HAND_START == smplx_index["right_index1"]
    body = smplx.joint_names.JOINT_NAMES[J.BODY_POSE_SLICE]
    assert body[0] == "left_hip" and body[-1] == "right_wrist"


def test_counts_match_the_named_joints():
    names = smplx.joint_names.JOINT_NAMES[:C.NUM_JOINTS]
    fingers = [n for n in names if FINGER_JOINT.match(n)]
    assert len(fingers) == 2 * C.NUM_HAND_JOINTS == 2 * C.NUM_FINGERS * C.JOINTS_PER_FINGER
    assert {FINGER_JOINT.match(n).group(2) for n in fingers} == set(J.FINGER_NAMES)
    assert len(J.FINGER_NAMES) == C.NUM_FINGERS
    assert len(set(ANATOMY) - set(J.FACE_JOINT_NAMES)) == C.NUM_BODY_JOINTS
    assert len(J.FACE_JOINT_NAMES) == C.NUM_FACE_JOINTS
    assert 1 + len(ANATOMY) + len(fingers) == C.NUM_JOINTS == len(J.PARENTS)
    # the joint after the last hand joint in smplx's table is no longer a skeleton joint
    assert smplx.joint_names.JOINT_NAMES[C.NUM_JOINTS] == "nose"
    assert C.POSEDIRS_DIM == 9 * (C.NUM_JOINTS - 1)


def test_body_and_face_parents_follow_the_anatomy():
    assert J.PARENTS[J.JOINT_INDEX["pelvis"]] == -1
    for joint, parent in ANATOMY.items():
        assert name_of(J.PARENTS[J.JOINT_INDEX[joint]]) == parent, joint


def test_every_finger_is_a_chain_from_its_wrist():
    for i, name in enumerate(J.JOINT_NAMES):
        m = FINGER_JOINT.match(name)
        if not m:
            continue
        side, finger, k = m.group(1), m.group(2), int(m.group(3))
        parent = name_of(J.PARENTS[i])
        assert parent == (f"{side}_wrist" if k == 1 else f"{side}_{finger}{k - 1}"), name
        chain = [name_of(j) for j in J.chain_to_root(i)]
        assert chain[k] == f"{side}_wrist", chain            # k steps up to the wrist ...
        assert chain[-1] == "pelvis"                          # ... and on to the root
        assert [FINGER_JOINT.match(n).group(2) for n in chain[:k]] == [finger] * k


def test_leaves_are_fingertips_feet_jaw_and_eyes():
    leaves = {n for i, n in enumerate(J.JOINT_NAMES) if not J.children(i)}
    tips = {f"{s}_{f}3" for s in ("left", "right") for f in J.FINGER_NAMES}
    assert leaves == tips | {"left_foot", "right_foot", "jaw", "left_eye_smplhf", "right_eye_smplhf"}
    assert {name_of(c) for c in J.children(J.JOINT_INDEX["spine3"])} == {"neck", "left_collar", "right_collar"}


def test_mirror_pairs_are_named_left_and_right():
    for i, name in enumerate(J.JOINT_NAMES):
        m = J.MIRROR[i]
        if name.startswith("left_"):
            assert name_of(m) == "right_" + name[len("left_"):]
        elif name.startswith("right_"):
            assert name_of(m) == "left_" + name[len("right_"):]
        else:
            assert m == i, name
        # mirrored joints hang from mirrored parents
        if J.PARENTS[i] >= 0:
            assert J.PARENTS[m] == J.MIRROR[J.PARENTS[i]], name
    left = [n for n in J.JOINT_NAMES if n.startswith("left_")]
    right = [n for n in J.JOINT_NAMES if n.startswith("right_")]
    assert len(left) == len(right) == 4 + 4 + 1 + C.NUM_HAND_JOINTS     # leg, arm, eye, hand


def test_kintree_table_is_smplx_file_layout():
    k = J.kintree_table()
    assert k.dtype == np.int64 and k.shape == (2, C.NUM_JOINTS)
    np.testing.assert_array_equal(k[1], np.arange(C.NUM_JOINTS))
    assert k[0, 0] == -1                                       # the root, as smplx loads it
    for j in range(1, C.NUM_JOINTS):                           # every parent comes before its child
        assert 0 <= k[0, j] < j
        if name_of(j) in ANATOMY:
            assert name_of(k[0, j]) == ANATOMY[name_of(j)], name_of(j)
