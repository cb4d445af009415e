"""No-skating: the anchored part's drift between execution frames is undone by κ (§3.4)."""
import numpy as np
import pytest

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.latent import LatentError
from demos_ros.core.synthesis.no_skating import (
    NoSkatingConfig,
    anchor_code,
    apply_offset,
    no_skating_offset,
)

from synthesis_motions import walk

LEFT = [JOINT_INDEX["left_ankle"], JOINT_INDEX["left_foot"]]
RIGHT = [JOINT_INDEX["right_ankle"], JOINT_INDEX["right_foot"]]
L, I, S, Y = AnchorState.LOCOMOTION, AnchorState.IDLE, AnchorState.SITTING, AnchorState.LYING


def _frames(B, seed=0):
    """Joints of two execution frames: the body moved and deformed a little between them."""
    rng = np.random.default_rng(seed)
    prev = rng.normal(scale=0.3, size=(B, 55, 3))
    now = prev + rng.normal(scale=0.02, size=(B, 55, 3)) + rng.normal(scale=0.05, size=(B, 1, 3))
    return prev, now


def test_the_stance_foot_gap_closes_by_kappa():
    prev, now = _frames(4)
    state = np.array([L, L, I, S])
    phase = np.array([0.2, 0.7, 0.0, 0.0])                  # left stance, right stance, -, -
    off = no_skating_offset(prev, now, state, phase, state, phase + 0.03, kappa=0.6)
    moved = now + off[:, None]                              # the whole body translates
    anchored = [LEFT, RIGHT, LEFT + RIGHT,
                [JOINT_INDEX[n] for n in ("pelvis", "left_hip", "right_hip")]]
    for b, joints in enumerate(anchored):
        gap_before = prev[b, joints].mean(0) - now[b, joints].mean(0)
        gap_after = prev[b, joints].mean(0) - moved[b, joints].mean(0)
        np.testing.assert_allclose(gap_after, 0.4 * gap_before, atol=1e-12)   # closer by exactly κ of the gap
    np.testing.assert_allclose(off[0], 0.6 * (prev[0, LEFT].mean(0) - now[0, LEFT].mean(0)))


def test_the_back_anchors_a_lying_body_and_vertical_can_be_dropped():
    prev, now = _frames(1, seed=1)
    back = [JOINT_INDEX[n] for n in ("pelvis", "spine1", "spine2", "spine3")]
    off = no_skating_offset(prev, now, [Y], [0.0], [Y], [0.0], kappa=0.6)
    np.testing.assert_allclose(off[0], 0.6 * (prev[0, back].mean(0) - now[0, back].mean(0)))
    flat = no_skating_offset(prev, now, [Y], [0.0], [Y], [0.0], kappa=0.6, vertical=False)
    np.testing.assert_allclose(flat[0], [off[0, 0], off[0, 1], 0.0])


def test_nothing_moves_when_the_anchor_changes():
    prev, now = _frames(5, seed=2)
    s_prev = np.array([L, L, I, S, AnchorState.INVALID])
    p_prev = np.array([0.45, 0.98, 0.0, 0.0, 0.0])
    s_now = np.array([L, L, L, L, AnchorState.INVALID])
    p_now = np.array([0.52, 0.01, 0.1, 0.1, 0.0])           # stance switch, wrap = switch, idle -> walk, ...
    off = no_skating_offset(prev, now, s_prev, p_prev, s_now, p_now, kappa=0.6)
    np.testing.assert_array_equal(off, 0.0)


def test_anchor_codes():
    np.testing.assert_array_equal(anchor_code(np.array([I, L, L, S, Y, -1]), np.array([0, 0.1, 0.5, 0, 0, 0])),
                                  [0, 1, 2, 3, 4, 5])


def test_apply_offset_translates_every_frame():
    m = walk(B=2)
    off = np.array([[0.1, -0.2, 0.01], [0.0, 0.0, 0.0]])
    out = apply_offset(m, off)
    np.testing.assert_allclose(out.t, m.t + off[:, None])
    np.testing.assert_array_equal(out.r6, m.r6)
    with pytest.raises(LatentError, match="offset"):
        apply_offset(m, np.zeros(3))


def test_bad_inputs_are_refused():
    prev, now = _frames(2)
    with pytest.raises(LatentError, match="joints_now"):
        no_skating_offset(prev, now[:1], [I, I], [0, 0], [I, I], [0, 0], 0.6)
    with pytest.raises(LatentError, match="state_now"):
        no_skating_offset(prev, now, [I, I], [0, 0], [I], [0, 0], 0.6)
    with pytest.raises(ValueError, match="kappa"):
        NoSkatingConfig(kappa=1.5)


def test_stance_from_height_anchors_the_lower_foot_whatever_the_phase():
    prev, now = _frames(1, seed=3)
    for j in (prev, now):
        j[0, LEFT, 2], j[0, RIGHT, 2] = 0.3, 0.05          # the right foot is down, the phase says left
    state, phase = np.array([L]), np.array([0.2])
    off = no_skating_offset(prev, now, state, phase, state, phase + 0.03, kappa=0.6, stance_from="height")
    gap = prev[0, RIGHT].mean(0) - now[0, RIGHT].mean(0)
    np.testing.assert_allclose(off[0], 0.6 * gap, atol=1e-12)
    assert anchor_code(state, phase)[0] == 1 and anchor_code(state, phase, now)[0] == 2
    with pytest.raises(ValueError, match="stance_from"):
        NoSkatingConfig(stance_from="feet")


def test_an_anchor_that_moved_farther_than_max_drift_is_not_held():
    prev, now = _frames(2, seed=4)
    now[0, LEFT] = prev[0, LEFT] + [0.03, 0.0, 0.0]          # a planted foot skating 3 cm: held
    now[1, LEFT] = prev[1, LEFT] + [0.12, 0.0, 0.0]          # a swinging foot the phase calls planted
    state, phase = np.array([L, L]), np.array([0.2, 0.2])
    off = no_skating_offset(prev, now, state, phase, state, phase + 0.03, kappa=0.6, max_drift=0.08)
    np.testing.assert_allclose(off[0], [-0.6 * 0.03, 0.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(off[1], 0.0)
    held = no_skating_offset(prev, now, state, phase, state, phase + 0.03, kappa=0.6)   # no limit: the paper
    np.testing.assert_allclose(held[1], [-0.6 * 0.12, 0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="max_drift"):
        NoSkatingConfig(max_drift=0.0)
