"""Adapter from the project's motion generator (``demos_ros.core.motion``) to
:class:`demos_ros.core.dataset.record.MotionRecord`."""
from __future__ import annotations

import numpy as np

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.record import MotionRecord


class GeneratorMotionSource:
    """Motions of one scene from ``demos_ros.core.motion``."""

    name = "generator"
    has_latent = False

    def __init__(self, generator, world_cfg, ds_cfg: DatasetConfig) -> None:
        self.generator = generator
        self.world_cfg = world_cfg
        self.ds_cfg = ds_cfg

    @classmethod
    def create(cls, world_cfg, ds_cfg: DatasetConfig) -> "GeneratorMotionSource":
        from demos_ros.core.dataset.generate import GenerationSetupError

        try:
            import demos_ros.core.motion as motion  # noqa: F401
        except ImportError as exc:
            raise GenerationSetupError(
                "the motion generator (demos_ros.core.motion) is not available "
                f"({exc}); use --motions synthetic to exercise the dataset pipeline with "
                "kinematic test walks") from exc
        raise GenerationSetupError("demos_ros.core.motion has no generator entry point this adapter knows")

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        raise NotImplementedError
