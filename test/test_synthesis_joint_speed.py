"""The joint speed limit (``loop.max_joint_step``): no output joint jumps farther than the limit."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.config import LoopConfig
from demos_ros.core.synthesis.joint_speed import limit_joint_step, limit_offset_step
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud
from test_synthesis_synthesiser import START, UNGROUNDED, _run


@pytest.fixture(scope="module")
def bj():
    return BodyJoints.build(BodyModel.from_config(), tiny_networks().prior)


def _bodies(B=3, seed=0):
    rng = np.random.default_rng(seed)
    t = np.column_stack([rng.uniform(-1, 1, B), rng.uniform(-1, 1, B), np.full(B, 0.9)])
    r6 = np.tile([1.0, 0, 0, 0, 1.0, 0], (B, 1))
    return t, r6, np.zeros((B, 10)), rng.normal(size=(B, 56))


def test_a_pose_jump_is_cut_to_the_limit_and_small_steps_pass(bj):
    t, r6, betas, prev_pose = _bodies()
    prev_joints = bj.joints(t, r6, betas, prev_pose)
    rng = np.random.default_rng(1)
    pose = prev_pose.copy()
    pose[0] += 0.05 * rng.normal(size=56)                    # body 0 leaps (the tiny prior is steep)
    pose[1] += 0.01 * rng.normal(size=56)                    # body 1 barely moves
    free = bj.joints(t, r6, betas, pose)
    before = np.linalg.norm(free - prev_joints, axis=-1).max(1)
    assert before[0] > 0.15 and before[1] < 0.05 and before[2] == 0
    out_pose, joints, body_pose = limit_joint_step(bj, prev_joints, prev_pose, t, r6, betas, pose, 0.1, iters=4)
    after = np.linalg.norm(joints - prev_joints, axis=-1).max(1)
    assert after[0] <= 0.1 and after[0] > 0.05               # cut to the limit, not frozen
    np.testing.assert_array_equal(out_pose[1:], pose[1:])    # within the limit: untouched
    np.testing.assert_allclose(joints[1:], free[1:])
    frac = (out_pose[0] - prev_pose[0]) / (pose[0] - prev_pose[0])
    np.testing.assert_allclose(frac, frac[0])                # on the line between the two poses
    want_j, want_bp = bj.joints_and_pose(t, r6, betas, out_pose)
    np.testing.assert_allclose(joints, want_j, atol=1e-5)    # the joints and pose are those of the returned pose
    np.testing.assert_allclose(body_pose, want_bp, atol=1e-5)


def test_without_a_limit_or_a_previous_frame_the_pose_is_as_given(bj):
    t, r6, betas, pose = _bodies()
    prev = bj.joints(t + 1.0, r6, betas, pose)
    for args in ((prev, pose, None), (None, None, 0.1)):
        out, joints, _ = limit_joint_step(bj, args[0], args[1], t, r6, betas, pose + 1.0, args[2])
        np.testing.assert_array_equal(out, pose + 1.0)
        np.testing.assert_allclose(joints, bj.joints(t, r6, betas, pose + 1.0))


def test_a_root_jump_alone_is_left_to_the_divergence_guard(bj):
    t, r6, betas, pose = _bodies()
    prev = bj.joints(t, r6, betas, pose)
    out, joints, _ = limit_joint_step(bj, prev, pose, t + [0.5, 0, 0], r6, betas, pose, 0.1)
    np.testing.assert_array_equal(out, pose)                  # no pose brings it within: the pose stays
    np.testing.assert_allclose(joints, prev + [0.5, 0, 0], atol=1e-6)


def test_the_synthesiser_keeps_every_joint_step_within_the_limit(bj):
    parts = (tiny_networks(), BodyModel.from_config(), furnished_cloud())
    limit, steps = 0.05, {}
    for lim in (None, limit):
        cfg = dataclasses.replace(UNGROUNDED, loop=LoopConfig(max_joint_step=lim, hypothesis_every=1),
                                  no_skating=dataclasses.replace(UNGROUNDED.no_skating, kappa=0.0))  # nothing after it
        frames = _run(parts, starts=(START,), ticks=10, cfg=cfg)[2]
        J = np.stack([f.joints[0] for f in frames])                                   # (T, 55, 3) as output
        P = np.stack([np.concatenate([f.latent[0], f.hand[0]]) for f in frames])      # (T, 56) output poses
        t, r6, betas = (np.stack([getattr(f, n)[0] for f in frames]) for n in ("t", "r6", "betas"))
        np.testing.assert_allclose(J, bj.joints(t, r6, betas, P), atol=1e-5)          # the output is one body
        root = bj.joints(t[1:], r6[1:], betas[1:], P[:-1])                             # new root, previous pose
        steps[lim] = (np.linalg.norm(np.diff(J, axis=0), axis=-1).max(1),
                      np.linalg.norm(root - J[:-1], axis=-1).max(1), P,                # what the root alone moves
                      np.linalg.norm(np.diff(t, axis=0), axis=-1))
    (free, _, P_free, _), (limited, root_only, P_lim, pelvis) = steps[None], steps[limit]
    assert (free > limit).any() and not np.allclose(P_free, P_lim)                      # it had work to do
    ok = (limited <= limit + 1e-5) | (limited <= root_only + 1e-5) | (pelvis >= limit)   # or the root's own step
    assert ok.all(), (limited, root_only, pelvis)


def test_a_root_offset_after_the_pose_limit_is_cut_to_the_limit():
    rng = np.random.default_rng(3)
    prev = rng.normal(size=(3, 55, 3))
    joints = prev + rng.uniform(-0.01, 0.01, (3, 55, 3))
    joints[0, 10] = prev[0, 10] + [0.17, 0.0, 0.0]                 # a foot 17 cm ahead, inside 0.18
    joints[2, 10] = prev[2, 10] + [0.25, 0.0, 0.0]                 # already beyond the limit
    off = np.array([[0.05, 0.0, 0.0], [0.02, 0.01, 0.0], [0.04, 0.0, 0.0]])
    out = limit_offset_step(joints, prev, off, 0.18)
    step = np.linalg.norm(joints + out[:, None] - prev, axis=-1).max(1)
    assert step[0] == pytest.approx(0.18, abs=1e-9)                 # cut to the limit, same direction
    np.testing.assert_allclose(np.cross(out[0], off[0]), 0.0, atol=1e-12)
    np.testing.assert_array_equal(out[1], off[1])                  # small enough: as given
    assert step[2] == pytest.approx(np.linalg.norm(joints[2] - prev[2], axis=-1).max(), abs=1e-9)  # no worse
    back = -off[2]                                                  # an offset that shortens the step passes
    np.testing.assert_allclose(limit_offset_step(joints[2:], prev[2:], back[None], 0.18)[0], back)
    assert limit_offset_step(joints, prev, off, None) is off and limit_offset_step(joints, None, off, 0.18) is off


def test_the_limit_is_validated():
    with pytest.raises(ValueError, match="max_joint_step"):
        LoopConfig(max_joint_step=0.0)
    assert LoopConfig(max_joint_step=None).max_joint_step is None
