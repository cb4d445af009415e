"""Per-motion walking style: the small, seeded differences between walkers and strides.

People do not walk like clockwork: stride length and cadence vary between
walkers within the normal band at the same speed, arms swing more or less,
the pelvis sways more or less, one leg is a little quicker or bends a
little more than the other, and stride times vary by ≈ 2-3 %
(``MOTION_FACTS``: "Variability").  :func:`sample_style` draws one
:class:`GaitStyle` per motion from the ranges of :class:`MotionConfig`;
:func:`neutral_style` is the clockwork walker (all scales 1, no noise).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.procedural.config import MotionConfig


@dataclass(frozen=True)
class GaitStyle:
    """How one walker walks (sampled once per motion)."""

    # step length x this and step duration x this at the same speed (cadence / this):
    # a longer-striding or a quicker-stepping walker
    stride_scale: float = 1.0
    # x the shoulder swing amplitude (motion.arm_swing_deg)
    arm_swing_scale: float = 1.0
    # x the lateral pelvis sway (motion.pelvis_sway)
    sway_scale: float = 1.0
    # left-foot steps last (1 + a), right-foot steps (1 - a) of their duration
    step_time_asymmetry: float = 0.0
    # deg, the left swing knee peaks this much above motion.knee_swing_peak_deg, the right as much below
    knee_peak_asymmetry_deg: float = 0.0
    # coefficient of variation of single step durations (a stride's CV is ≈ 1 / sqrt(2) of it)
    step_time_noise: float = 0.0
    # seed of the step-to-step noise (mixed with each walk's own step count and length)
    noise_seed: int = 0

    def step_noise(self, n: int, length: float) -> np.ndarray:
        """(n,) step-duration factors 1 + e, e ~ N(0, step_time_noise^2) clipped at 2.5 sigma."""
        if self.step_time_noise <= 0.0:
            return np.ones(n)
        rng = np.random.default_rng([self.noise_seed, n, int(round(1000.0 * length))])
        e = np.clip(rng.standard_normal(n), -2.5, 2.5) * self.step_time_noise
        return 1.0 + e


def neutral_style() -> GaitStyle:
    """The walker of the configuration's defaults: no scaling, asymmetry or noise."""
    return GaitStyle()


def sample_style(cfg: MotionConfig, rng: np.random.Generator) -> GaitStyle:
    """One walker's :class:`GaitStyle`, uniform in the ``style_*`` ranges of ``cfg``."""
    u = lambda r: float(rng.uniform(*r))  # noqa: E731
    sign = lambda: float(rng.choice([-1.0, 1.0]))  # noqa: E731
    return GaitStyle(stride_scale=u(cfg.style_stride_scale), arm_swing_scale=u(cfg.style_arm_swing_scale),
                     sway_scale=u(cfg.style_sway_scale),
                     step_time_asymmetry=sign() * u(cfg.style_step_time_asymmetry),
                     knee_peak_asymmetry_deg=sign() * u(cfg.style_knee_peak_asymmetry_deg),
                     step_time_noise=u(cfg.style_step_time_noise),
                     noise_seed=int(rng.integers(2 ** 31)))
