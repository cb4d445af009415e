"""The no-network predictors: exact on the motions they model."""
import numpy as np

from demos_ros.core import rotations
from demos_ros.core.constants import HORIZON
from demos_ros.core.eval import baseline


def test_constant_velocity_continues_a_steady_turning_walk_exactly():
    K, v, w = HORIZON, np.array([0.04, 0.01, 0.0]), 0.02                 # m/frame, rad/frame about z
    i = np.arange(-1, K + 1)                                             # frames T-1 .. T+K
    t = np.array([1.0, 2.0, 0.95]) + i[:, None] * v                      # (K+2, 3)
    r6 = rotations.matrix_to_rot6d(rotations.matrix_from_yaw(0.3 + w * i))
    pt, pr = baseline.constant_velocity_route(t[None, 0], t[None, 1], r6[None, 0], r6[None, 1], K)
    assert pt.shape == (1, K, 3) and pr.shape == (1, K, 6)
    assert np.allclose(pt[0], t[2:]) and np.allclose(pr[0], r6[2:], atol=1e-9)


def test_static_route_and_held_pose_repeat_frame_T():
    t0, r0 = np.array([[1.0, 2.0, 3.0]]), rotations.matrix_to_rot6d(np.eye(3))[None]
    t, r6 = baseline.static_route(t0, r0, 5)
    assert np.all(t == t0[:, None]) and np.all(r6 == r0[:, None])
    pose = np.arange(6.0).reshape(2, 3)
    held = baseline.held_pose(pose, 4)
    assert held.shape == (2, 4, 3) and np.all(held[:, 2] == pose)
