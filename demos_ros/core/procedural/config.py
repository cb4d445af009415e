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
    arm_swing_deg: float = 17.0
    # deg, mean elbow flexion while walking (20-40 deg)
    elbow_flexion_deg: float = 25.0
    # s, gaussian time constant with which the body yaw follows the path
    yaw_smoothing: float = 0.35
    # --- upper body while walking, turning on the spot, planned-path heading ---
    # share of arm_swing_deg kept at a standstill: the swing grows linearly from
    # this share to the full amplitude at 1.3 m/s (people swing their arms even
    # when slow; wrist fore-aft 0.3-0.5 m at 1-1.4 m/s)
    arm_swing_floor: float = 0.3
    # deg, elbow flexion amplitude with the swing (flexed forward, extended back;
    # range twice this: motion capture 18-28 deg, norm 15-30)
    elbow_swing_deg: float = 10.0
    # deg, axial rotation amplitude of the shoulder line against the pelvis at
    # 1.3 m/s, in phase with the opposite arm (counter-rotation, ~5-10 deg each way)
    thorax_rotation_deg: float = 6.0
    # deg, largest body turn per footstep when turning on the spot before and after
    # a walk (people turn 90-180 deg in 2-4 steps)
    turn_step_deg: float = 50.0
    # s, duration of one turning step on the spot (lift to heel strike)
    turn_step_duration: float = 0.42
    # deg, a walk whose start (or requested end) yaw differs from the path tangent by
    # more than this turns on the spot first (last); smaller differences blend into
    # the first (last) step (facing within 30 deg of the direction of travel)
    turn_on_spot_deg: float = 25.0
    # m, a walk that ends with such a turn stops this far short of its end and steps
    # back onto it while turning (the toes clear the seat or bed it arrives facing)
    turn_end_back: float = 0.15
    # m, gaussian smoothing (along the path) of the walked path: the vertices of the
    # planner's polyline (0.1 m apart) and its joins become smooth turns instead of
    # one-frame kinks of the pelvis direction; a straight end stays where it was
    path_smoothing: float = 0.3
    # s, standing still between activities
    idle_duration: tuple[float, float] = (1.0, 2.5)
    # s, stand-to-sit (1.5-2.5 s)
    sit_duration: tuple[float, float] = (1.8, 2.2)
    # s, sitting still
    sit_idle_duration: tuple[float, float] = (2.0, 4.0)
    # deg, peak trunk flexion while sitting down (30-45 deg)
    trunk_flexion_deg: float = 38.0
    # --- sit-to-stand (demos_ros.core.procedural.stand_up): its own motion, not the
    # sit-down reversed; MOTION_FACTS "Sitting down / standing up"
    # s, from the start of the forward lean to standing (sit-to-stand takes 1.5-2.5 s)
    stand_up_duration: tuple[float, float] = (1.6, 2.2)
    # share of stand_up_duration at which the pelvis starts to rise (end of the
    # flexion-momentum phase, ~35-45 % of the movement)
    stand_up_seat_off: float = 0.4
    # deg, peak forward lean of the pelvis -> neck line, reached just after seat-off
    # (30-45 deg), sampled per motion
    stand_up_lean_deg: tuple[float, float] = (34.0, 42.0)
    # m, the pelvis slides forward on the seat until it is this far in front of the
    # rearmost heel at seat-off (centre of mass over the feet)
    stand_up_pelvis_ahead: float = 0.04
    # m, drawn back, the heels stop this far in front of the seat's front edge
    stand_up_heel_gap: float = 0.02
    # s, drawing the feet back (one after the other) before leaning forward
    feet_back_duration: float = 0.6
    # s, sit-to-lie and lie-to-sit (3-5 s)
    lie_duration: tuple[float, float] = (3.5, 4.5)
    # s, lying still
    lie_idle_duration: tuple[float, float] = (3.0, 6.0)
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
    # slows steps whose foot joint would pass walk.STEP_CAP_MARGIN of it: the longest strides
    # of fast walks (at 0.149 m, straight 1.6 m/s walks run up to 1.5 % below the
    # requested speed, bench/gait.py) and single steps whose foot travels
    # further (the outer foot in a tight turn); under the Step 4 bound of 0.15 m
    max_joint_step: float = 0.149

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
    style_arm_swing_scale: tuple[float, float] = (0.85, 1.15)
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
        check_range("motion.stand_up_duration", self.stand_up_duration, 0.5)
        check_range("motion.stand_up_lean_deg", self.stand_up_lean_deg, 0.0)
        if not 0.15 <= self.stand_up_seat_off <= 0.7:
            raise ValueError(f"motion.stand_up_seat_off must be in [0.15, 0.7], got {self.stand_up_seat_off}")
        if self.stand_up_lean_deg[1] > 60.0:
            raise ValueError(f"motion.stand_up_lean_deg must stay <= 60 deg, got {self.stand_up_lean_deg}")
        if self.stand_up_heel_gap < 0 or self.feet_back_duration < 0.2:
            raise ValueError("motion.stand_up_heel_gap must be >= 0 m and feet_back_duration >= 0.2 s")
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
        if not 0.0 <= self.arm_swing_floor <= 1.0:
            raise ValueError(f"motion.arm_swing_floor must be in [0, 1], got {self.arm_swing_floor}")
        if self.elbow_swing_deg < 0 or self.thorax_rotation_deg < 0:
            raise ValueError("motion.elbow_swing_deg and thorax_rotation_deg must be >= 0")
        if not 10.0 <= self.turn_step_deg <= 90.0 or self.turn_step_duration < 0.2:
            raise ValueError("motion.turn_step_deg must be in [10, 90] deg and turn_step_duration >= 0.2 s, "
                             f"got {self.turn_step_deg}, {self.turn_step_duration}")
        if not 0.0 <= self.turn_on_spot_deg <= 90.0:
            raise ValueError(f"motion.turn_on_spot_deg must be in [0, 90], got {self.turn_on_spot_deg}")
        if not 0.0 <= self.turn_end_back <= 0.4:
            raise ValueError(f"motion.turn_end_back must be in [0, 0.4] m, got {self.turn_end_back}")
        if self.path_smoothing < 0:
            raise ValueError(f"motion.path_smoothing must be >= 0 m, got {self.path_smoothing}")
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
