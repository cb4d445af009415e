"""Per-motion walking style (demos_ros.core.procedural.style) and the walk's use of it."""
from __future__ import annotations

import numpy as np
import pytest

from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.style import GaitStyle, neutral_style, sample_style

CFG = MotionConfig()


def test_sampled_styles_lie_in_the_configured_ranges():
    rng = np.random.default_rng(0)
    styles = [sample_style(CFG, rng) for _ in range(200)]
    for field, rng_ in (("stride_scale", CFG.style_stride_scale), ("arm_swing_scale", CFG.style_arm_swing_scale),
                        ("sway_scale", CFG.style_sway_scale), ("step_time_noise", CFG.style_step_time_noise)):
        v = np.array([getattr(s, field) for s in styles])
        assert v.min() >= rng_[0] and v.max() <= rng_[1], field
        assert v.max() - v.min() > 0.5 * (rng_[1] - rng_[0]), field          # the range is used
    asym = np.array([s.step_time_asymmetry for s in styles])
    assert np.abs(asym).max() <= CFG.style_step_time_asymmetry[1]
    assert (asym > 0).any() and (asym < 0).any()                              # either leg may be quicker
    knee = np.array([s.knee_peak_asymmetry_deg for s in styles])
    assert np.abs(knee).max() <= CFG.style_knee_peak_asymmetry_deg[1]


def test_the_same_seed_gives_the_same_walker():
    a = sample_style(CFG, np.random.default_rng(7))
    b = sample_style(CFG, np.random.default_rng(7))
    c = sample_style(CFG, np.random.default_rng(8))
    assert a == b
    assert a != c


def test_step_noise_has_the_style_cv_and_is_repeatable():
    s = GaitStyle(step_time_noise=0.03, noise_seed=3)
    e = s.step_noise(4000, 12.0)
    assert e.std() == pytest.approx(0.03, rel=0.05)
    assert e.mean() == pytest.approx(1.0, abs=0.002)
    np.testing.assert_array_equal(e, s.step_noise(4000, 12.0))
    assert not np.array_equal(s.step_noise(20, 12.0), s.step_noise(20, 9.0))   # each walk its own


def test_the_neutral_walker_has_no_noise():
    np.testing.assert_array_equal(neutral_style().step_noise(10, 5.0), np.ones(10))


def test_a_style_range_below_zero_is_rejected():
    with pytest.raises(ValueError, match="style_sway_scale"):
        MotionConfig(style_sway_scale=(-0.1, 1.0))
