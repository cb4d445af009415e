"""Settings of the online synthesis: section ``synthesis`` of ``config/synthesis.yaml``.

One frozen dataclass per part, gathered in :class:`SynthesisConfig`; the
perception settings are those of section ``perception`` (the networks were
trained on maps made with them)::

    cfg = SynthesisConfig.from_config()                                   # config/*.yaml
    cfg = SynthesisConfig.from_config(loop={"on_goal": "next"})           # override a key
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Iterable, Optional

from demos_ros.core.config import ConfigError, load_section, load_section_merged, shipped_config_files
from demos_ros.core.constants import FPS
from demos_ros.core.perception import PerceptionConfig
from demos_ros.core.synthesis.blending import BlendConfig
from demos_ros.core.synthesis.elevation_graph import ElevationGraphConfig
from demos_ros.core.synthesis.foot_lock import FootLockConfig
from demos_ros.core.synthesis.goals import GoalConfig
from demos_ros.core.synthesis.grounding import GroundingConfig
from demos_ros.core.synthesis.no_skating import NoSkatingConfig
from demos_ros.core.synthesis.route_correction import RouteCorrectionConfig

__all__ = ["LoopConfig", "SynthesisConfig"]


@dataclass(frozen=True)
class LoopConfig:
    """The tick loop: rate, goals, re-planning."""

    rate_hz: float = FPS             # ticks per second; one executed frame per tick (paper: 30 FPS)
    goal_tolerance: float = 0.3      # ε, m: a goal is reached within this horizontal distance (not given)
    on_goal: str = "stop"            # stop: stay at the goal (idle); next: sample the next goal with GoalNet
    sample_goals: bool = True        # bodies without a goal get one from GoalNet + the elevation filter
    goal_state_from_map: bool = True  # the sampled goal's state from the cell under t̂_g (seat: sit, bed: lie)
    replan_every: int = 15           # ticks between A* re-plans (also on a new cloud and on a new goal)
    crop_voxel: float = 0.05         # m, voxel of the nearest-point crop (= dataset.cloud_voxel of the training data)
    max_step: float = 0.5            # m, a larger pelvis jump in one tick counts as divergence: the body holds
    net_fast_path: bool = True       # RouteNet + PoseNet as one traced, frozen TorchScript graph per batch size
    # (traced_networks.py: the same outputs, ~20-30 % less time on one thread; the first tick traces, ~1 s)
    flush_denormal: bool = True      # torch.set_flush_denormal(True) for the process: subnormal floats (from the
    # fp16-shipped weights) slow the CPU kernels
    retry_refused: bool = True       # a refused user goal is checked again at every re-plan (new cloud) until accepted
    hypothesis_every: int = 1        # demos: ticks per new hypothesis Ŝ_T (paper 1: every tick); between them the
    # buffer S̈ is executed frame by frame (route correction and no-skating still every tick); a new goal
    # hypothesises at once
    max_speed: Optional[float] = None  # m/s, mean horizontal speed RouteNet's route is limited to before PoseNet
    # reads it (route_length.py, beyond the paper; None: no limit)
    route_to_goal: bool = False      # RouteNet's route never runs past a floor goal (route_length.py, beyond the paper)
    max_joint_step: Optional[float] = None  # m, largest joint step between output frames; a larger one moves the
    # pose back towards the previous frame's (joint_speed.py, beyond the paper; None: no limit)
    scene_ticks: int = 1             # ticks over which update_scene's cloud is prepared on the tick thread (beyond the
    # paper; 1: at once in update_scene); the n-th tick after the cloud uses it, the previous scene until then
    scene_around_hypotheses: bool = False  # with scene_ticks > 1: the slices go to the ticks that are not expected
    # to hypothesise (the buffer's cadence at the cloud's arrival), so a hypothesis tick carries no slice; the cloud
    # is then in use by the n-th tick, earlier when the last of them hypothesises (beyond the paper)
    prefetch_inputs: bool = False    # the networks' inputs of the next tick's hypothesis computed at the end of the
    # tick before, and used when its scene, bodies and goals are still the same (else computed again): the same
    # motion, the perception moved off the hypothesis tick (beyond the paper)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"synthesis.loop.rate_hz must be > 0, got {self.rate_hz}")
        if not (math.isfinite(self.goal_tolerance) and self.goal_tolerance > 0):
            raise ValueError(f"synthesis.loop.goal_tolerance must be > 0 m, got {self.goal_tolerance}")
        if self.on_goal not in ("stop", "next"):
            raise ValueError(f"synthesis.loop.on_goal must be 'stop' or 'next', got {self.on_goal!r}")
        if self.replan_every < 1:
            raise ValueError(f"synthesis.loop.replan_every must be >= 1 tick, got {self.replan_every}")
        if int(self.hypothesis_every) != self.hypothesis_every or self.hypothesis_every < 1:
            raise ValueError(f"synthesis.loop.hypothesis_every must be an integer >= 1 tick (paper 1), "
                             f"got {self.hypothesis_every}")
        if int(self.scene_ticks) != self.scene_ticks or self.scene_ticks < 1:
            raise ValueError(f"synthesis.loop.scene_ticks must be an integer >= 1 tick (1: at once), "
                             f"got {self.scene_ticks}")
        if self.max_speed is not None and not (math.isfinite(self.max_speed) and self.max_speed > 0):
            raise ValueError(f"synthesis.loop.max_speed must be a speed > 0 m/s or null (no limit), got {self.max_speed}")
        if self.max_joint_step is not None and not (math.isfinite(self.max_joint_step) and self.max_joint_step > 0):
            raise ValueError(f"synthesis.loop.max_joint_step must be a distance > 0 m or null (no limit), "
                             f"got {self.max_joint_step}")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"synthesis.loop.max_step must be > 0 m, got {self.max_step}")
        if self.crop_voxel < 0:
            raise ValueError(f"synthesis.loop.crop_voxel must be >= 0 m, got {self.crop_voxel}")


@dataclass(frozen=True)
class SynthesisConfig:
    """Everything the synthesiser reads; see each part's module for its fields."""

    loop: LoopConfig = field(default_factory=LoopConfig)
    blend: BlendConfig = field(default_factory=BlendConfig)
    route: RouteCorrectionConfig = field(default_factory=RouteCorrectionConfig)
    no_skating: NoSkatingConfig = field(default_factory=NoSkatingConfig)
    grounding: GroundingConfig = field(default_factory=GroundingConfig)
    foot_lock: FootLockConfig = field(default_factory=FootLockConfig)
    graph: ElevationGraphConfig = field(default_factory=ElevationGraphConfig)
    goal: GoalConfig = field(default_factory=GoalConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "SynthesisConfig":
        """Section ``synthesis`` (its keys: loop, blend, route, no_skating, grounding, foot_lock, graph, goal) and
        section ``perception`` of the config files; an override of a part is merged into the file's
        (``loop={"on_goal": "next"}`` changes that key only)."""
        if "perception" in overrides:
            raise ConfigError("synthesis: perception settings live in section 'perception' (config/perception.yaml)")
        files = list(paths) if paths is not None else shipped_config_files()
        cfg = load_section_merged(cls, "synthesis", files, overrides)
        return dataclasses.replace(cfg, perception=load_section(PerceptionConfig, "perception", files))
