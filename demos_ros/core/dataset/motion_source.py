"""Adapter from the project's motion generator (``demos_ros.core.procedural``) to
:class:`demos_ros.core.dataset.record.MotionRecord`.

The generator's record carries ``t``, ``R`` (T, 3, 3), ``betas``,
``body_pose`` (T, 21, 3), ``hand_pose`` (T, 2, 12) PCA, ``states``,
``phase`` and ``segments`` [(name, first frame, frame count)]; the dataset
stores ``r6`` (the 6-D form of ``R``), ``omega`` (phase step per frame,
:func:`demos_ros.core.dataset.windows.phase_steps`) and a motion kind named
after the most involved activity in it (lie > sit > walk > idle); the goal
of every frame is the start of the next rest segment of at least 1 s
(:func:`demos_ros.core.dataset.windows.segment_goal_frames`).
"""
from __future__ import annotations

import logging

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.record import MotionRecord
from demos_ros.core.dataset.windows import phase_steps, segment_goal_frames
from demos_ros.core.procedural.generator import MotionGenerationError, MotionGenerator, SceneContext
from demos_ros.core.world.config import WorldConfig

log = logging.getLogger(__name__)


def motion_kind(states: np.ndarray, segments=()) -> str:
    """Kind of a motion: lie / sit / walk / idle, from its states (and segment names)."""
    names = " ".join(str(s[0]) for s in segments).lower()
    if (states == 3).any() or "lie" in names or "lying" in names:
        return "lie"
    if (states == 2).any() or "sit" in names:
        return "sit"
    if (states == 1).any() or "walk" in names:
        return "walk"
    return "idle"


def from_generator_record(rec) -> MotionRecord:
    """Convert one ``demos_ros.core.procedural`` record into the dataset's record."""
    states = np.asarray(rec.states, np.int8)
    phase = np.asarray(rec.phase, np.float32)
    R = np.asarray(rec.R, np.float64)
    segments = list(getattr(rec, "segments", ()) or ())
    goal = segment_goal_frames(segments, len(states)) if segments else None
    return MotionRecord(
        t=rec.t, r6=rotations.matrix_to_rot6d(R), betas=np.asarray(rec.betas)[:10],
        body_pose=rec.body_pose, hand_pca=rec.hand_pose, state=states, phase=phase,
        omega=phase_steps(phase, states), kind=motion_kind(states, segments), goal_frame=goal)


class GeneratorMotionSource:
    """Motions of one scene from ``demos_ros.core.procedural`` (the generator is built by the caller)."""

    name = "generator"

    def __init__(self, generator: MotionGenerator, world_cfg: WorldConfig, ds_cfg: DatasetConfig) -> None:
        self.generator = generator
        self.world_cfg = world_cfg
        self.ds_cfg = ds_cfg

    def generator_records(self, scene, count: int, rng: np.random.Generator) -> list:
        """Up to ``count`` generator records in ``scene`` (a seed the generator cannot
        realise is skipped, at most 3 * count + 3 of them)."""
        ctx = SceneContext.build(scene, self.world_cfg)               # semantics, planner, SDF: once per scene
        out, failures = [], 0
        while len(out) < count and failures < 3 * count + 3:
            seed = int(rng.integers(2**31 - 1))
            try:
                out.append(self.generator.generate(ctx, seed, program=self.ds_cfg.motion_program))
            except MotionGenerationError as exc:
                failures += 1
                log.info("scene %s: motion seed %d skipped: %s", scene.scene_id, seed, exc)
        return out

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        out = []
        for rec in self.generator_records(scene, count, rng):
            if abs(float(rec.fps) - self.ds_cfg.fps) > 1e-6:
                raise ValueError(f"the motion generator made {rec.fps} FPS motions; the dataset is "
                                 f"{self.ds_cfg.fps} FPS (config/dataset.yaml fps)")
            out.append(from_generator_record(rec))
        return out
