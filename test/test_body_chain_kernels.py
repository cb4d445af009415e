"""The compiled kinematic chain gives the torch chain's joints and axis-angle poses."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from demos_ros.core import rotations
from demos_ros.core.body import chain_kernels
from demos_ros.core.body.model import BodyModel, smplx_to_world
from demos_ros.core.body.skinning import skin
from demos_ros.core.synthesis.body_joints import BodyJoints
from nets_samples import tiny_networks


@pytest.fixture(scope="module")
def bj():
    return BodyJoints.build(BodyModel.from_config(), tiny_networks().prior)


def _torch_chain(bj, t, r6, betas, pose):
    """The batched torch composition (skinning with one vertex, the world map, the quaternion route)."""
    with torch.no_grad():
        rot = bj.rotations(pose)
        J, _ = skin(bj.tables, torch.as_tensor(betas, dtype=torch.float32), rot)
        R = rotations.rot6d_to_matrix(torch.as_tensor(r6, dtype=torch.float32))
        world = smplx_to_world(J, J[:, 0], R, torch.as_tensor(t, dtype=torch.float32))
        return world.numpy().astype(np.float64), rotations.matrix_to_axis_angle(rot[:, 1:22]).numpy()


@pytest.mark.parametrize("scale", [0.0, 0.5, 2.0])
def test_compiled_chain_equals_the_torch_chain(bj, scale):
    rng = np.random.default_rng(int(scale * 10))
    B = 4
    t = rng.normal(size=(B, 3))
    r6 = np.asarray(rotations.matrix_to_rot6d(rotations.axis_angle_to_matrix(rng.normal(size=(B, 3)))))
    betas = rng.normal(size=(B, 10))
    pose = rng.normal(size=(B, 56)) * scale
    joints, body_pose = bj.joints_and_pose(t, r6, betas, pose)
    want_j, want_aa = _torch_chain(bj, t, r6, betas, pose)
    np.testing.assert_allclose(joints, want_j, atol=2e-5)
    np.testing.assert_allclose(body_pose, want_aa, atol=2e-5)
    assert joints.shape == (B, 55, 3) and body_pose.shape == (B, 21, 3) and body_pose.dtype == np.float32


def test_axis_angle_near_zero_and_near_pi_round_trips():
    """Rotations near the identity and near a half turn come back as the vectors that made them."""
    aa = np.array([[1e-9, -2e-9, 0.0], [0.0, 0.0, 0.0], [np.pi - 1e-6, 0.0, 0.0], [0.3, -1.2, 0.7],
                   [0.0, 2.0, 2.0]] + [[0.1, 0.0, 0.0]] * 16)                    # 21 body joints
    rot = np.asarray(rotations.axis_angle_to_matrix(aa))[None]                   # (1, 21, 3, 3)
    rest = np.zeros((1, 55, 3))
    _, got = chain_kernels.posed_joints(rot, np.zeros((1, 30, 3)), rest, np.r_[-1, np.zeros(54, np.int64)],
                                        np.eye(3)[None], np.zeros((1, 3)))
    np.testing.assert_allclose(got[0], aa, atol=1e-7)
