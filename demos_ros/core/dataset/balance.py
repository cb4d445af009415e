"""A generator motion source that balances the states of the frames it makes.

With program ``auto`` every program a scene allows is equally likely, and
lying is rare in the samples (a bed in about half of the rooms, and a lie
motion lies for ~1/6 of its frames).  :class:`StateBalancedSource` keeps a
running count of the ground-truth states of the frames it has made and
picks each motion's program from the scene's options: ``lie`` while the
lying share is below ``DatasetConfig.balance_lying`` and the scene has a
reachable bed, else ``sit`` while the sitting share is below
``balance_sitting`` and the scene has a reachable seat, else ``auto``.  A
program that does not fit (e.g. no bed edge fits the body) falls back to
``auto`` for that motion seed.  The counts are per source instance (per
worker process), so the mix of the whole dataset is the mix of the
workers' mixes.
"""
from __future__ import annotations

import logging

import numpy as np

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.procedural.generator import MotionGenerationError, MotionGenerator, SceneContext
from demos_ros.core.record import MotionRecord
from demos_ros.core.states.anchor_state import NUM_STATES, AnchorState
from demos_ros.core.world.config import WorldConfig

log = logging.getLogger(__name__)


def pick_program(counts: np.ndarray, has_bed: bool, has_seat: bool, lying: float, sitting: float) -> str:
    """Program of the next motion from the frames per trainable state made so far
    ``counts (NUM_STATES,)`` (indexed by :class:`AnchorState`) and the scene's options."""
    total = max(int(counts.sum()), 1)
    if has_bed and counts[AnchorState.LYING] / total < lying:
        return "lie"
    if has_seat and counts[AnchorState.SITTING] / total < sitting:
        return "sit"
    return "auto"


class StateBalancedSource:
    """Motions of one scene from ``demos_ros.core.procedural``, programs picked to balance states."""

    name = "generator"

    def __init__(self, generator: MotionGenerator, world_cfg: WorldConfig, ds_cfg: DatasetConfig) -> None:
        self.generator = generator
        self.world_cfg = world_cfg
        self.ds_cfg = ds_cfg
        self.counts = np.zeros(NUM_STATES, np.int64)            # frames made so far per trainable state

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        """Up to ``count`` motions in ``scene`` (a seed that fits no program is skipped,
        at most 3 * count + 3 of them)."""
        ctx = SceneContext.build(scene, self.world_cfg)
        sem = ctx.semantics
        has_bed = any(any(b.reachable) for b in sem.beds)
        has_seat = any(s.reachable for s in sem.seats)
        out, failures = [], 0
        while len(out) < count and failures < 3 * count + 3:
            seed = int(rng.integers(2**31 - 1))
            program = pick_program(self.counts, has_bed, has_seat, self.ds_cfg.balance_lying,
                                   self.ds_cfg.balance_sitting)
            try:
                rec = self.generator.generate(ctx, seed, program=program)
            except MotionGenerationError as exc:
                log.info("scene %s: motion seed %d, program %s: %s; trying auto", scene.scene_id, seed,
                         program, exc)
                try:
                    rec = self.generator.generate(ctx, seed, program="auto")
                except MotionGenerationError as exc2:
                    failures += 1
                    log.info("scene %s: motion seed %d skipped: %s", scene.scene_id, seed, exc2)
                    continue
            st = rec.state[rec.state >= 0].astype(np.int64)       # INVALID (-1) frames are not counted
            self.counts += np.bincount(st, minlength=NUM_STATES)[:NUM_STATES]
            out.append(rec)
        return out
