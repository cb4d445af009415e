"""Latent motion and its time-variant blending S̈_T = (1 − α^ν) Ŝ_T + α^ν S̈_{T−1}[τ+1] (§3.4)."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.rotations import axis_angle_to_rot6d, rot6d_to_matrix
from demos_ros.core.synthesis.blending import BlendConfig, blend, blend_weights
from demos_ros.core.synthesis.latent import LatentError

from synthesis_motions import walk


def test_weights_follow_alpha_to_the_nu():
    w = blend_weights(60, 4.0)
    assert w.shape == (60,)
    np.testing.assert_allclose(w[0], (59 / 60) ** 4)
    assert w[-1] == 0.0
    assert np.all(np.diff(w) < 0)                       # the previous buffer fades out over the horizon
    np.testing.assert_allclose(blend_weights(4, 1.0), [0.75, 0.5, 0.25, 0.0])
    with pytest.raises(ValueError, match="nu"):
        BlendConfig(nu=0.0)


def test_no_previous_returns_the_hypothesis():
    h = walk()
    assert blend(None, h) is h


def test_blending_a_motion_with_itself_shifted_returns_it():
    # a previous buffer one frame behind a constant-velocity walk predicts exactly the same future
    m = walk(B=2)
    prev = dataclasses.replace(m, t=m.t - (m.t[:, 1:2] - m.t[:, :1]),
                               pose=np.concatenate([m.pose[:, :1], m.pose[:, :-1]], axis=1),
                               state_prob=np.concatenate([m.state_prob[:, :1], m.state_prob[:, :-1]], axis=1),
                               phase=np.concatenate([m.phase[:, :1], m.phase[:, :-1]], axis=1))
    out = blend(prev, m)
    for f in ("t", "r6", "pose", "state_prob", "phase"):
        np.testing.assert_allclose(getattr(out, f), getattr(m, f), atol=1e-12, err_msg=f)


def test_first_frame_follows_the_previous_buffer_and_the_last_is_the_hypothesis():
    prev = walk(B=3, seed=1)
    hyp = walk(B=3, seed=2, yaw=0.8, origin=(1.0, -2.0, 0.7), phase0=0.4)
    out = blend(prev, hyp)
    w0 = blend_weights(60, 4.0)[0]
    np.testing.assert_allclose(out.t[:, 0], (1 - w0) * hyp.t[:, 0] + w0 * prev.t[:, 1])
    np.testing.assert_allclose(out.pose[:, 0], (1 - w0) * hyp.pose[:, 0] + w0 * prev.pose[:, 1])
    d_prev = np.linalg.norm(out.t[:, 0] - prev.t[:, 1], axis=-1)
    d_hyp = np.linalg.norm(out.t[:, 0] - hyp.t[:, 0], axis=-1)
    assert np.all(d_prev < d_hyp)
    for f in ("t", "r6", "pose", "state_prob", "phase"):
        np.testing.assert_allclose(getattr(out, f)[:, -1], getattr(hyp, f)[:, -1], atol=1e-12, err_msg=f)
    np.testing.assert_allclose(out.state_prob.sum(-1), 1.0)


def test_blended_orientations_are_rotations():
    rng = np.random.default_rng(3)
    prev, hyp = walk(B=4, seed=3), walk(B=4, seed=4)
    prev = dataclasses.replace(prev, r6=axis_angle_to_rot6d(rng.normal(size=(4, 60, 3))))
    hyp = dataclasses.replace(hyp, r6=axis_angle_to_rot6d(rng.normal(size=(4, 60, 3))))
    # one frame blending nearly opposite orientations (180 deg about z) at equal weight
    tau = 40
    hyp.r6[0, tau] = axis_angle_to_rot6d(np.zeros(3))
    prev.r6[0, tau + 1] = axis_angle_to_rot6d(np.array([0.0, 0.0, np.pi]))
    out = blend(prev, hyp, BlendConfig(nu=np.log(0.5) / np.log((60 - tau - 1) / 60)))
    R = rot6d_to_matrix(out.r6)                                            # (B, K, 3, 3)
    np.testing.assert_allclose(R.swapaxes(-1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(out.r6[..., :3], R[..., :, 0], atol=1e-12)  # r6 is the matrix's columns
    np.testing.assert_allclose(out.r6[0, tau], hyp.r6[0, tau], atol=1e-12)  # degenerate: the hypothesis'


def test_phase_blends_across_the_wrap():
    prev, hyp = walk(B=1), walk(B=1)
    prev = dataclasses.replace(prev, phase=np.full((1, 60), 0.98))
    hyp = dataclasses.replace(hyp, phase=np.full((1, 60), 0.02))
    out = blend(prev, hyp)
    dist = np.minimum(out.phase, 1.0 - out.phase)                # circular distance to 0
    assert np.all(dist <= 0.02 + 1e-12)
    assert np.all((out.phase >= 0.0) & (out.phase < 1.0))
    assert out.phase[0, 0] > 0.9                                 # frame 0 still mostly the previous 0.98
    np.testing.assert_allclose(out.phase[0, -1], 0.02)


def test_reset_bodies_take_the_hypothesis():
    prev, hyp = walk(B=3, seed=1), walk(B=3, seed=2, yaw=1.0)
    out = blend(prev, hyp, reset=np.array([False, True, False]))
    full = blend(prev, hyp)
    for f in ("t", "r6", "pose", "state_prob", "phase"):
        np.testing.assert_allclose(getattr(out, f)[1], getattr(hyp, f)[1], atol=1e-12, err_msg=f)
        np.testing.assert_array_equal(getattr(out, f)[[0, 2]], getattr(full, f)[[0, 2]])
    with pytest.raises(LatentError, match="reset"):
        blend(prev, hyp, reset=np.array([True]))


def test_mismatched_or_bad_motions_are_refused():
    with pytest.raises(LatentError, match=r"\(B, K\)"):
        blend(walk(B=2), walk(B=3))
    m = walk()
    with pytest.raises(LatentError, match="pose"):
        dataclasses.replace(m, pose=m.pose[..., :32])
    with pytest.raises(LatentError, match="non-finite"):
        dataclasses.replace(m, t=np.where(np.arange(3) == 1, np.nan, m.t))
    with pytest.raises(LatentError, match="softmax"):
        dataclasses.replace(m, state_prob=m.state_prob * 3)
    with pytest.raises(LatentError, match="phase"):
        dataclasses.replace(m, phase=m.phase + 1.5)


def test_execution_frame_and_shift():
    m = walk(B=2)
    e = m.execution_frame()
    np.testing.assert_array_equal(e.t, m.t[:, 0])
    np.testing.assert_array_equal(e.state, np.argmax(m.state_prob[:, 0], -1))
    s = m.shifted(2)
    np.testing.assert_array_equal(s.t[:, 0], m.t[:, 2])
    np.testing.assert_array_equal(s.t[:, -3:], m.t[:, [-1, -1, -1]])
