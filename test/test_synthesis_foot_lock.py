"""The foot lock (beyond the paper): a planted foot stays put, the leg re-posed by two-bone IK."""
import dataclasses

import numpy as np
import pytest
import torch

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, smplx_to_world
from demos_ros.core.body.skinning import full_rotations, skin
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.foot_lock import ANKLE, BALL, HIP, KNEE, FootLock, FootLockConfig
from nets_samples import tiny_networks
from synthesis_scenes import furnished_cloud
from test_synthesis_synthesiser import START, _run

FLAT = staticmethod(lambda xy: np.zeros(len(xy)))       # a floor at z = 0 everywhere
STAND = 0.025                                            # m, standing height of the balls


@pytest.fixture(scope="module")
def bj():
    return BodyJoints.build(BodyModel.from_config(), tiny_networks().prior)


def _forward(bj, t, r6, betas, body_pose):
    """(B, 55, 3) world joints of an axis-angle ``body_pose (B, 21, 3)`` (no hands)."""
    B = len(t)
    body = torch.as_tensor(np.asarray(rotations.axis_angle_to_matrix(np.asarray(body_pose, np.float32))))
    J, _ = skin(bj.tables, torch.as_tensor(betas, dtype=torch.float32), full_rotations(body, torch.zeros(B, 2, 15, 3)))
    R = torch.as_tensor(np.asarray(rotations.rot6d_to_matrix(r6)), dtype=torch.float32)
    return smplx_to_world(J, J[:, 0], R, torch.as_tensor(t, dtype=torch.float32)).numpy().astype(np.float64)


def _bodies(bj, B=4, seed=0):
    rng = np.random.default_rng(seed)
    t = np.column_stack([rng.uniform(-1, 1, B), rng.uniform(-1, 1, B), np.full(B, 0.9)])
    r6 = np.asarray(rotations.matrix_to_rot6d(np.stack([rotations.matrix_from_yaw(y) for y in rng.uniform(-3, 3, B)])))
    betas = rng.normal(0, 1, (B, 10))
    pose = np.concatenate([rng.normal(0, 0.7, (B, 32)), np.zeros((B, 24))], 1)
    joints, body_pose = bj.joints_and_pose(t, r6, betas, pose)
    return t, r6, betas, joints, body_pose


class _Fixed(FootLock):
    """A lock whose corrections are given (the IK alone)."""

    def __init__(self, delta):
        super().__init__(FootLockConfig(), len(delta))
        self.delta = delta

    def correction(self, ball, state, floor, ball_height):
        return self.delta


def test_the_leg_ik_puts_ankle_and_ball_on_the_target_and_the_pose_agrees(bj):
    t, r6, betas, joints, body_pose = _bodies(bj)
    delta = np.zeros((4, 2, 3))
    delta[:, 0] = [0.06, -0.03, 0.02]
    delta[1:, 1] = [-0.04, 0.02, -0.01]                   # body 0: its right leg stays as it was
    J, P = _Fixed(delta).apply(joints, body_pose, r6, np.zeros(4, int), FLAT, np.full(4, STAND))
    F = _forward(bj, t, r6, betas, P)
    np.testing.assert_allclose(F, J, atol=2e-5)                                       # the pose makes these joints
    np.testing.assert_allclose(J[:, BALL], joints[:, BALL] + delta, atol=2e-3)
    np.testing.assert_allclose(J[:, ANKLE], joints[:, ANKLE] + delta, atol=2e-3)
    np.testing.assert_allclose(J[:, HIP], joints[:, HIP], atol=1e-9)                  # the hips stay
    others = np.setdiff1d(np.arange(55), np.concatenate([KNEE, ANKLE, BALL]))
    np.testing.assert_allclose(J[:, others], joints[:, others], atol=1e-9)
    np.testing.assert_array_equal(P[0, KNEE[1] - 1], body_pose[0, KNEE[1] - 1])       # untouched leg
    # the foot keeps its world orientation: the ankle -> ball vector is the same
    np.testing.assert_allclose(J[:, BALL] - J[:, ANKLE], joints[:, BALL] - joints[:, ANKLE], atol=2e-5)


def test_without_a_correction_the_frame_is_as_given(bj):
    _, r6, _, joints, body_pose = _bodies(bj)
    J, P = _Fixed(np.zeros((4, 2, 3))).apply(joints, body_pose, r6, np.zeros(4, int), FLAT, np.full(4, STAND))
    assert J is joints and P is body_pose


def test_a_leg_is_not_thrown_farther_than_the_joint_step_limit(bj):
    _, r6, _, joints, body_pose = _bodies(bj)
    lock = _Fixed(np.zeros((4, 2, 3)))
    lock.apply(joints, body_pose, r6, np.zeros(4, int), FLAT, np.full(4, STAND), max_step=0.05)
    lock.delta = np.zeros((4, 2, 3))
    lock.delta[:, 0] = [0.25, 0.1, 0.0]                                  # a 27 cm correction at once
    J, _ = lock.apply(joints, body_pose, r6, np.zeros(4, int), FLAT, np.full(4, STAND), max_step=0.05)
    step = np.linalg.norm(J - joints, axis=-1).max(1)                    # the networks' frame did not move
    assert np.all(step <= 0.05 + 1e-9)
    J2, _ = _Fixed(lock.delta).apply(joints, body_pose, r6, np.zeros(4, int), FLAT, np.full(4, STAND))
    assert np.linalg.norm(J2 - joints, axis=-1).max() > 0.2             # unguarded it would have


def _balls(T, slide=0.004, lift_at=None):
    """(T, 1, 2, 3) balls standing at STAND, the left one sliding ``slide`` m per frame along x,
    rising 8 cm from frame ``lift_at``."""
    b = np.zeros((T, 1, 2, 3))
    b[:, 0, 1, 1] = -0.2
    b[:, 0, 0, 0] = slide * np.arange(T)
    b[..., 2] = STAND
    if lift_at is not None:
        b[lift_at:, 0, 0, 2] += 0.08
    return b


def _outputs(lock, balls, state=AnchorState.LOCOMOTION, floor=FLAT):
    return np.stack([b + lock.correction(b, np.array([state]), floor, np.array([STAND])) for b in balls])


def test_a_planted_foot_the_networks_slide_stays_where_it_was_put_down():
    out = _outputs(FootLock(FootLockConfig(), 1), _balls(30))
    left = out[1:, 0, 0]                                  # locked from the second tick on
    np.testing.assert_allclose(left, np.broadcast_to(left[0], left.shape), atol=1e-12)
    np.testing.assert_allclose(out[:, 0, 1], _balls(30)[:, 0, 1], atol=1e-12)   # a still foot is where it is


def test_a_lifted_foot_is_let_go_and_returns_to_the_networks_foot():
    cfg = FootLockConfig()
    balls = _balls(40, slide=0.004, lift_at=20)
    out = _outputs(FootLock(cfg, 1), balls)
    np.testing.assert_allclose(out[19, 0, 0], out[1, 0, 0], atol=1e-12)            # held up to the lift
    gap = np.linalg.norm(out[19:, 0, 0, :2] - balls[19:, 0, 0, :2], axis=-1)        # 7 cm left behind
    assert gap[0] == pytest.approx(0.004 * 18, abs=1e-9)
    assert gap[1] == pytest.approx(0.0, abs=1e-12)                                  # back within one chase step
    np.testing.assert_allclose(out[20:, 0, 0], balls[20:, 0, 0], atol=1e-12)


def test_a_foot_the_networks_dragged_away_is_let_go_and_stepped_not_dragged():
    cfg = FootLockConfig()
    slide = 0.008
    balls = _balls(60, slide=slide)
    out = _outputs(FootLock(cfg, 1), balls)
    held = np.linalg.norm(out[1:, 0, 0] - out[1, 0, 0], axis=-1) < 1e-9
    r = 1 + int(np.argmin(held))                                                    # the first tick it moves
    assert slide * (r - 1) == pytest.approx(cfg.release_distance, abs=2 * slide)
    steps = np.linalg.norm(np.diff(out[:, 0, 0], axis=0), axis=-1)
    assert steps.max() <= np.hypot(cfg.chase_step, cfg.step_height) + 1e-9         # no jump back
    assert out[r, 0, 0, 2] > STAND + 0.03                                           # lifted on its way
    back = r + int(np.argmax(np.linalg.norm(out[r:, 0, 0] - balls[r:, 0, 0], axis=-1) < 1e-12))
    assert back - r <= int(np.ceil(cfg.release_distance / cfg.chase_step))          # back in a step or two
    assert np.linalg.norm(out[back + 4, 0, 0] - out[back + 1, 0, 0]) < 1e-9         # and planted again


def test_no_lock_while_sitting_over_unknown_floor_under_a_table_or_for_a_moving_foot():
    balls = _balls(10)
    for state, floor, b in ((AnchorState.SITTING, FLAT, balls), (AnchorState.LOCOMOTION,
                                                                 lambda xy: np.full(len(xy), np.nan), balls),
                            (AnchorState.LOCOMOTION, lambda xy: np.full(len(xy), 0.8), balls),   # under a table top
                            (AnchorState.LOCOMOTION, FLAT, _balls(10, slide=0.05))):
        np.testing.assert_array_equal(_outputs(FootLock(FootLockConfig(), 1), b, state, floor), b)


def test_the_synthesisers_output_pose_makes_its_output_joints(bj):
    parts = (tiny_networks(), BodyModel.from_config(), furnished_cloud())
    loose = FootLockConfig(height_margin=0.5, engage_step=0.5)          # the tiny networks' feet lock too
    runs = {on: _run(parts, starts=(START,), ticks=8,
                     cfg=dataclasses.replace(SynthesisConfig(), foot_lock=dataclasses.replace(loose, enabled=on)))[2]
            for on in (False, True)}
    for f in runs[True]:
        np.testing.assert_allclose(_forward(bj, f.t, f.r6, f.betas, f.body_pose)[:, :22], f.joints[:, :22], atol=2e-4)
    legs = [j - 1 for j in np.concatenate([HIP, KNEE, ANKLE])]
    changed = [not np.allclose(a.body_pose[:, legs], b.body_pose[:, legs]) for a, b in zip(runs[False], runs[True])]
    assert any(changed)                                                  # the lock re-posed legs


@pytest.mark.parametrize("field, value", [("height_margin", 0.0), ("engage_step", -1.0),
                                          ("release_distance", float("nan")), ("step_height", 0.0),
                                          ("chase_step", -0.1), ("max_below", 0.0)])
def test_the_settings_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        FootLockConfig(**{field: value})
