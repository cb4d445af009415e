"""Lying wherever a bed allows: bed-edge seated poses for statures 1.5-1.9 m, the lying pose
on the mattress, and typed errors that tell "no bed" from "no usable bed"."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from demos_ros.core.body.sequence import forward_frames
from demos_ros.core.procedural.generator import (
    MotionGenerationError, MotionGenerator, NoFurnitureError, NoUsableFurnitureError, SceneContext,
)
from demos_ros.core.procedural.lie import fit_lying
from demos_ros.core.procedural.pose import to_smplx_body_pose
from demos_ros.core.procedural.skeleton import Skeleton
from demos_ros.core.world.layout import generate_scene

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def gen():
    return MotionGenerator.from_config()


def context(seed: int) -> SceneContext:
    """Semantics and planners of a procedural room (no SDF: these tests only fit poses)."""
    return SceneContext.build(generate_scene(seed, "room"), sdf=lambda p: np.ones(len(p)))


def test_stature_betas_give_the_requested_height(gen):
    for h in (1.5, 1.9):
        b = gen.betas_for_stature(h)
        with torch.no_grad():
            v = gen.model.forward_smplx(torch.as_tensor(b[None], dtype=torch.float32), torch.zeros(1, 63),
                                        torch.zeros(1, 2, 45)).vertices[0].numpy()
        assert np.ptp(v[:, 1]) == pytest.approx(h, abs=0.01)
    with pytest.raises(MotionGenerationError, match="stature"):
        gen.betas_for_stature(3.0)


# room 31: a 0.585 m bed (short bodies cannot reach the floor sitting deep on it);
# room 38: a 0.46 m bed
@pytest.mark.parametrize("room", [31, 38])
@pytest.mark.parametrize("stature", [1.5, 1.9])
def test_every_body_sits_on_a_bed_edge_and_lies_on_the_mattress(gen, room, stature):
    ctx = context(room)
    bed = ctx.semantics.beds[0]
    side = int(np.argmax(bed.reachable))
    sk = Skeleton.from_model(gen.model, gen.betas_for_stature(stature), gen.parts)
    _, yaw, near, seated = gen.bed_edge_pose(sk, ctx, bed, side)
    assert seated.usable(gen.contact.contact_distance), (seated.gluteus_gap, seated.clear)
    lying = fit_lying(gen.model, sk, gen.parts, bed, seated, near)
    v = forward_frames(gen.model, lying.t[None], lying.R[None], sk.betas, to_smplx_body_pose(lying.local[None]),
                       np.zeros((1, 2, 12)))["vertices"][0]
    u = np.array([np.cos(bed.yaw), np.sin(bed.yaw)])
    across = (v[:, :2] - np.asarray(bed.center[:2])) @ np.array([-u[1], u[0]])
    assert np.abs(across).max() <= 0.5 * bed.size[1] - 0.02       # nothing hangs over a long side


def test_no_bed_and_no_usable_bed_are_different_errors(gen):
    ctx = context(30)                                               # a room without a bed
    assert not ctx.semantics.beds
    with pytest.raises(NoFurnitureError, match="has no bed.*'walk' or 'sit'"):
        gen.generate(ctx, 0, "lie")
    ctx = context(31)
    sem = ctx.semantics
    blocked = dataclasses.replace(sem, beds=tuple(dataclasses.replace(b, reachable=(False,) * len(b.reachable))
                                                  for b in sem.beds))
    ctx_blocked = dataclasses.replace(ctx, semantics=blocked)
    with pytest.raises(NoUsableFurnitureError, match="1 bed.*no long side.*reachable"):
        gen.generate(ctx_blocked, 0, "lie")
    assert not issubclass(NoFurnitureError, NoUsableFurnitureError)
    assert issubclass(NoUsableFurnitureError, MotionGenerationError)
