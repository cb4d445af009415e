"""State balancing of generated motions (generate --balance-states) and the reported state mix."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from demos_ros.core.dataset import balance
from demos_ros.core.dataset.balance import StateBalancedSource, pick_program
from demos_ros.core.dataset.cli import build_parser
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import make_motion_source, state_mix, summary_lines
from demos_ros.core.dataset.motion_source import GeneratorMotionSource
from demos_ros.core.procedural.generator import NoUsableFurnitureError
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.world.config import WorldConfig

I, L, S, Y = AnchorState.IDLE, AnchorState.LOCOMOTION, AnchorState.SITTING, AnchorState.LYING


def test_pick_program_asks_for_the_state_that_is_short_where_the_scene_allows_it():
    c = np.array([80, 20, 0, 0])
    assert pick_program(c, True, True, 0.1, 0.15) == "lie"
    assert pick_program(c, False, True, 0.1, 0.15) == "sit"
    assert pick_program(c, False, False, 0.1, 0.15) == "auto"
    assert pick_program(np.array([60, 10, 20, 12]), True, True, 0.1, 0.15) == "auto"   # both reached


class StubGenerator:
    """Motions of fixed state mixes per program; ``lie`` fails for every ``fail_every``-th seed."""

    MIX = {"lie": [I] * 60 + [L] * 60 + [S] * 40 + [Y] * 40, "sit": [I] * 40 + [L] * 40 + [S] * 20,
           "auto": [I] * 50 + [L] * 50, "walk": [I] * 50 + [L] * 50}     # lie: 200 frames, 20 % lying

    def __init__(self):
        self.asked = []

    def generate(self, ctx, seed, program="auto"):
        self.asked.append(program)
        if program == "lie" and len(self.asked) % 4 == 0:
            raise NoUsableFurnitureError("no bed edge fits this body")
        return SimpleNamespace(state=np.array(self.MIX[program], np.int8))


@pytest.fixture
def stub_scenes(monkeypatch):
    """SceneContext.build returns the semantics named by the scene: 'bed', 'seat' or 'none'."""
    def build(scene, world_cfg):
        bed = SimpleNamespace(reachable=(True, False))
        seat = SimpleNamespace(reachable=True)
        beds, seats = {"bed": ((bed,), (seat,)), "seat": ((), (seat,)), "none": ((), ())}[scene.kind]
        return SimpleNamespace(semantics=SimpleNamespace(beds=beds, seats=seats))
    monkeypatch.setattr(balance.SceneContext, "build", staticmethod(build))


def test_balanced_source_reaches_the_lying_share_and_falls_back_where_lie_fails(stub_scenes):
    gen = StubGenerator()
    src = StateBalancedSource(gen, WorldConfig(), DatasetConfig(balance_lying=0.10, balance_sitting=0.15))
    rng = np.random.default_rng(0)
    recs = []
    for kind in ("bed", "none", "seat", "bed") * 4:          # a bed in half of the scenes
        recs += src.motions(SimpleNamespace(kind=kind, scene_id=kind), 3, rng)
    assert len(recs) == 48                                   # a failed lie becomes an auto motion
    assert "auto" in gen.asked[gen.asked.index("lie"):]      # ... and the fallback is auto
    states = np.concatenate([r.state for r in recs])
    assert (states == Y).mean() >= 0.08
    assert (states == S).mean() >= 0.10
    np.testing.assert_array_equal(src.counts, np.bincount(states, minlength=4))
    # only scenes with a reachable bed are asked for lie motions
    assert gen.asked.count("lie") <= 8 * 3


def test_make_motion_source_balances_only_when_asked():
    gen = StubGenerator()
    assert isinstance(make_motion_source("generator", WorldConfig(), DatasetConfig(), gen, True), StateBalancedSource)
    assert isinstance(make_motion_source("generator", WorldConfig(), DatasetConfig(), gen), GeneratorMotionSource)


def test_state_mix_is_reported_after_generation():
    counts = {"train": {"scenes": 3, "motions": 6, "frames": 3000, "samples": 90,
                        "samples_per_state": {"idle": 30, "locomotion": 40, "sitting": 10, "lying": 10}},
              "test": {"scenes": 1, "motions": 2, "frames": 1000, "samples": 10,
                       "samples_per_state": {"idle": 5, "locomotion": 5, "sitting": 0, "lying": 0}}}
    m = {"scenes": 4, "motions_per_scene": 2, "seed": 0, "motion_source": "generator", "workers": 1,
         "balance_states": True, "counts": counts, "samples_total": 100,
         "timings": {"wall_s": 1.0, "stage_s": {}, "samples_per_s": 100.0, "train_samples_per_s": 90.0}}
    mix = state_mix(m)
    assert mix == pytest.approx({"idle": 0.35, "locomotion": 0.45, "sitting": 0.10, "lying": 0.10})
    line = next(x for x in summary_lines(m) if x.startswith("state mix"))
    assert "lying 10.0 %" in line and "balanced" in line


def test_cli_flag_and_config_bounds():
    a = build_parser().parse_args(["generate", "--out", "x", "--scenes", "1", "--motions-per-scene", "1",
                                   "--balance-states"])
    assert a.balance_states
    with pytest.raises(ValueError, match="balance_lying"):
        DatasetConfig(balance_lying=1.5)
