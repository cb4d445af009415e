"""The project's motion generator (``demos_ros.core.procedural``) as a dataset motion source.

The generator makes :class:`demos_ros.core.record.MotionRecord` s directly
(``r6``, ``omega``, the motion kind and the goal frames of its named rest
segments included, see :mod:`demos_ros.core.record`); this source only
draws motion seeds and skips seeds whose program does not fit the scene.
The generator itself is built by the entry point (``MotionGenerator.from_config()``)
and passed in.
"""
from __future__ import annotations

import logging

import numpy as np

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.procedural.generator import MotionGenerationError, MotionGenerator, SceneContext
from demos_ros.core.record import MotionRecord
from demos_ros.core.world.config import WorldConfig

log = logging.getLogger(__name__)


class GeneratorMotionSource:
    """Motions of one scene from ``demos_ros.core.procedural`` (the generator is built by the caller)."""

    name = "generator"

    def __init__(self, generator: MotionGenerator, world_cfg: WorldConfig, ds_cfg: DatasetConfig) -> None:
        self.generator = generator
        self.world_cfg = world_cfg
        self.ds_cfg = ds_cfg

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        """Up to ``count`` motions in ``scene`` (a seed the generator cannot realise is
        skipped, at most 3 * count + 3 of them)."""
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
