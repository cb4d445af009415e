"""Settings of the procedural motion generator (section ``motion``, ``config/motion.yaml``).

Defaults follow typical adult figures (``MOTION_FACTS``: Perry & Burnfield,
Winter; ergonomics tables).  Lengths in metres, times in seconds, angles in
degrees where the field name ends in ``_deg``.  Ranges are ``(low, high)``
tuples sampled uniformly per motion.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

from demos_ros.core.config import check_range, load_section


@dataclass(frozen=True)
class MotionConfig:
    """All settings of :mod:`demos_ros.core.procedural`."""

    # m/s, walking speed sampled per walk (the 0.5-1.6)
    speed_range: tuple[float, float] = (0.5, 1.6)
    # cadence (steps/min) = cadence_at_rest + cadence_per_speed * v: 110 steps/min
    # at 1.3 m/s (normative 100-120), ~79 at 0.5 m/s, ~122 at 1.6 m/s
    cadence_at_rest: float = 60.0
    cadence_per_speed: float = 38.5
    # m, hip-to-ankle leg length the cadence law above is for (the beta = 0 body,
    # ~1.72 m tall).  Other bodies walk dynamically similar: step length scales
    # with leg length l and time with sqrt(l) at the same Froude speed, so short
    # legs take shorter, quicker steps at the same walking speed
    reference_leg_length: float = 0.79
    # m, lateral distance between the ankles while walking (step width ~0.1-0.2 m)
    step_width: float = 0.16
    # share of the gait cycle with both feet down at each end of stance (~10 %)
    double_support: float = 0.10
    # steps to reach the steady speed (and to stop): "2-3 steps"
    accel_steps: int = 2
    # deg, knee flexion the swing knee reaches at least (the clearance of the toes, which
    # point down in early swing, bends it further: measured peak 60-70 deg)
    knee_swing_peak_deg: float = 52.0
    # where in the swing (0 = toe-off, 1 = heel strike) the knee peaks (~70 % of
    # the cycle = ~20-35 % of the swing; the Zeni toe-off comes a little after lift-off)
    swing_peak_at: float = 0.22
    # deg, heel-up foot pitch (foot against the floor) at toe-off: the foot rolls
    # over the toes (the shank leans forward too, so the ankle itself is only
    # ~15-20 deg plantarflexed); a raised heel lets the trailing leg reach.
    # Measured motion capture: 60-90 deg at toe-off
    toe_off_pitch_deg: float = 68.0
    # deg, toe-up foot pitch at heel strike (the foot rolls over the heel; 20-35 deg)
    heel_strike_pitch_deg: float = 25.0
    # m, minimal toe/heel clearance during swing (1-2 cm)
    foot_clearance: float = 0.015
    # m, lateral pelvis sway amplitude at 1.3 m/s (~4 cm peak to peak); see pelvis_sway_exponent
    pelvis_sway: float = 0.02
    # deg, axial pelvis rotation amplitude (+-4 deg)
    pelvis_rotation_deg: float = 4.0
    # deg, pelvic obliquity amplitude (+-4 deg)
    pelvis_obliquity_deg: float = 3.0
    # deg, knee flexion of a standing body (the IK never locks the knee)
    knee_stand_deg: float = 6.0
    # deg, shoulder flexion/extension amplitude at 1.3 m/s (15-25 deg)
    arm_swing_deg: float = 20.0
    # deg, mean elbow flexion while walking (20-40 deg)
    elbow_flexion_deg: float = 25.0
    # s, gaussian time constant with which the body yaw follows the path
    yaw_smoothing: float = 0.35
    # s, standing still between activities
    idle_duration: tuple[float, float] = (1.0, 2.5)
    # s, stand-to-sit and sit-to-stand (1.5-2.5 s)
    sit_duration: tuple[float, float] = (1.8, 2.2)
    # s, sitting still
    sit_idle_duration: tuple[float, float] = (2.0, 4.0)
    # deg, peak trunk flexion while sitting down / standing up (30-45 deg)
    trunk_flexion_deg: float = 38.0
    # s, sit-to-lie and lie-to-sit (3-5 s)
    lie_duration: tuple[float, float] = (3.5, 4.5)
    # s, lying still
    lie_idle_duration: tuple[float, float] = (2.0, 4.0)
    # body shapes: betas ~ N(0, betas_std^2), clipped to +-betas_clip
    betas_std: float = 1.0
    betas_clip: float = 2.0
    # m, the generator lifts a body whose vertices reach deeper than this into
    # furniture (the quality target is < 2 cm at p99)
    max_penetration: float = 0.015
    # (the distance and speed below which a planned seat/bed/back contact is a
    # ground-truth anchor are the annotation's own: AnnotationConfig.contact_distance
    # and contact_speed, config/annotation.yaml, passed to MotionGenerator)
    # m, largest planned frame-to-frame displacement of the swinging foot joint
    # (the fastest joint of a walker, ~2.7x the walking speed at its peak).  It
    # caps straight walks (at 30 FPS and 0.145 m: 1.63 m/s, faster requested
    # speeds are reduced to that) and slows single steps whose foot travels
    # further (the outer foot in a tight turn)
    max_joint_step: float = 0.145

    # ---- gait shape and walker variability (bench/gait.py measures them; eval.gait) ----
    # The pelvis height of a walk follows from the stance leg: the leg of the last heel
    # strike holds it where its knee has the flexion below (the vertical excursion,
    # 4-5 cm per step, comes out of the leg geometry).
    # deg, stance knee at heel strike (clinical 0-6, motion capture 4-6)
    knee_heel_strike_deg: float = 5.0
    # deg, peak loading-response flexion of the stance knee (15-20 deg) ...
    knee_loading_deg: float = 16.0
    # ... at this share of the gait cycle (≈ 0.15)
    knee_loading_at: float = 0.11
    # deg, stance knee at mid-stance (≈ 35 % of the cycle; 0-5 deg)
    knee_midstance_deg: float = 4.0
    # deg, the trailing knee is bent at least this much at toe-off (pre-swing; with the heel
    # rise it reaches ≈ 35-40 deg): the knee never re-extends before toe-off
    knee_preswing_deg: float = 25.0
    # the sway amplitude scales with (1.3 m/s / v) ** this: slow walkers sway more
    # (mediolateral excursion ≈ 7 cm at 0.7 m/s, ≈ 4 cm at 1.6 m/s peak to peak)
    pelvis_sway_exponent: float = 0.7
    # per-motion style (demos_ros.core.procedural.style.GaitStyle), uniform in these ranges:
    # step length and duration x this at the same speed (stride within the normal band)
    style_stride_scale: tuple[float, float] = (0.94, 1.06)
    # x the shoulder swing amplitude
    style_arm_swing_scale: tuple[float, float] = (0.75, 1.25)
    # x the lateral pelvis sway
    style_sway_scale: tuple[float, float] = (0.75, 1.25)
    # |left/right step-time asymmetry| (left steps 1 + a, right 1 - a; small, random side)
    style_step_time_asymmetry: tuple[float, float] = (0.0, 0.02)
    # deg, |left/right difference of the swing knee peak| / 2
    style_knee_peak_asymmetry_deg: tuple[float, float] = (0.0, 1.5)
    # CV of single step durations (stride-time CV ≈ this / sqrt(2): 2-3 % in healthy adults,
    # measured 1.5-4 % over a few strides)
    style_step_time_noise: tuple[float, float] = (0.035, 0.05)

    def __post_init__(self) -> None:
        check_range("motion.speed_range", self.speed_range, 0.1)
        for name in ("idle_duration", "sit_duration", "sit_idle_duration", "lie_duration",
                     "lie_idle_duration"):
            check_range(f"motion.{name}", getattr(self, name), 0.0)
        if self.sit_duration[0] < 0.5 or self.lie_duration[0] < 1.0:
            raise ValueError("motion.sit_duration must start >= 0.5 s and lie_duration >= 1.0 s")
        if not 0.0 < self.double_support < 0.25:
            raise ValueError(f"motion.double_support must be in (0, 0.25), got {self.double_support}")
        if self.accel_steps < 1:
            raise ValueError(f"motion.accel_steps must be >= 1, got {self.accel_steps}")
        if not 0.1 <= self.swing_peak_at <= 0.6:
            raise ValueError(f"motion.swing_peak_at must be in [0.1, 0.6], got {self.swing_peak_at}")
        if not 20.0 <= self.knee_swing_peak_deg <= 80.0:
            raise ValueError(f"motion.knee_swing_peak_deg must be in [20, 80], got {self.knee_swing_peak_deg}")
        if self.cadence_at_rest <= 0 or self.cadence_per_speed < 0:
            raise ValueError("motion.cadence_at_rest must be > 0 and cadence_per_speed >= 0")
        if not self.reference_leg_length > 0:
            raise ValueError(f"motion.reference_leg_length must be > 0 m, got {self.reference_leg_length}")
        if self.step_width < 0 or self.foot_clearance < 0 or self.max_penetration <= 0:
            raise ValueError("motion.step_width, foot_clearance >= 0 and max_penetration > 0")
        if self.betas_std < 0 or self.betas_clip <= 0:
            raise ValueError("motion.betas_std >= 0 and betas_clip > 0")
        for name in ("style_stride_scale", "style_arm_swing_scale", "style_sway_scale",
                     "style_step_time_asymmetry", "style_knee_peak_asymmetry_deg", "style_step_time_noise"):
            check_range(f"motion.{name}", getattr(self, name), 0.0)
        if not 0.0 < self.knee_loading_at < 0.25:
            raise ValueError(f"motion.knee_loading_at must be in (0, 0.25) of the cycle, got {self.knee_loading_at}")
        if min(self.knee_heel_strike_deg, self.knee_midstance_deg) < 3.0 or self.knee_loading_deg > 40.0:
            raise ValueError("motion.knee_heel_strike_deg and knee_midstance_deg must be >= 3 deg "
                             "(the reach limit of a stance leg) and knee_loading_deg <= 40 deg")
        if self.max_joint_step <= 0:
            raise ValueError(f"motion.max_joint_step must be > 0, got {self.max_joint_step}")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "MotionConfig":
        """Load section ``motion`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "motion", paths, overrides)

    # ---------------------------------------------------------------- derived
    def cadence(self, speed):
        """Steps per minute at ``speed`` m/s (array or float)."""
        return self.cadence_at_rest + self.cadence_per_speed * speed

    def step_length(self, speed):
        """Metres per step (half a stride) at ``speed`` m/s."""
        return speed * 60.0 / self.cadence(speed)
