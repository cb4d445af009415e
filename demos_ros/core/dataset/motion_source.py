"""The project's motion generator (``demos_ros.core.procedural``) as a dataset motion source.

The generator makes :class:`demos_ros.core.record.MotionRecord` s directly
(``r6``, ``omega``, the motion kind and the goal frames of its named rest
segments included, see :mod:`demos_ros.core.record`); this source only
draws motion seeds and skips seeds whose program does not fit the scene.
"""
from __future__ import annotations

import logging

import numpy as np

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.record import MotionRecord

log = logging.getLogger(__name__)


class GeneratorMotionSource:
    """Motions of one scene from ``demos_ros.core.procedural``."""

    name = "generator"

    def __init__(self, make, world_cfg, ds_cfg: DatasetConfig) -> None:
        #: callable (scene, count, rng) -> list of MotionRecord
        self.make = make
        self.world_cfg = world_cfg
        self.ds_cfg = ds_cfg

    @classmethod
    def create(cls, world_cfg, ds_cfg: DatasetConfig) -> "GeneratorMotionSource":
        from demos_ros.core.dataset.generate import GenerationSetupError

        try:
            from demos_ros.core.procedural.generator import MotionGenerationError, MotionGenerator, SceneContext
        except ImportError as exc:
            raise GenerationSetupError(
                "the motion generator (demos_ros.core.procedural.generator.MotionGenerator) is not available "
                f"({exc}); use --motions synthetic to exercise the dataset pipeline with "
                "kinematic test walks") from exc
        gen = MotionGenerator.from_config()

        def make(scene, count, rng):
            ctx = SceneContext.build(scene, world_cfg)              # semantics, planner, SDF: once per scene
            out, failures = [], 0
            while len(out) < count and failures < 3 * count + 3:
                seed = int(rng.integers(2**31 - 1))
                try:
                    out.append(gen.generate(ctx, seed, program=ds_cfg.motion_program))
                except MotionGenerationError as exc:
                    failures += 1
                    log.info("scene %s: motion seed %d skipped: %s", scene.scene_id, seed, exc)
            return out

        return cls(make, world_cfg, ds_cfg)

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        return self.make(scene, count, rng)
