"""The heel rises with the knee in pre-swing: the toes stay planted and the trailing knee flexes into toe-off."""
from __future__ import annotations

import numpy as np
import pytest

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.procedural import walk as W
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.ik import knee_angle_for_distance
from demos_ros.core.procedural.skeleton import ANKLES, HIPS, KNEES, Skeleton
from demos_ros.core.procedural.stand import stand_at


@pytest.fixture(scope="module")
def stages():
    model = BodyModel.from_config()
    cfg = MotionConfig.from_config()
    sk = Skeleton.from_model(model, np.zeros(model.num_betas), part_vertex_ids(model))
    xy = np.stack([np.linspace(0.0, 7.0, 71), np.zeros(71)], -1)
    start = stand_at(sk, (0.0, 0.0), 0.0, 0.0)
    curve = W.PathCurve(xy, np.zeros(71), cfg.path_smoothing)
    plan = W.plan_walk(sk, cfg, start, curve, 1.4, None, 0)
    feet = tuple(W.foot_trajectory(sk, cfg, W.foot_stances(plan, start, f), plan.times, f,
                                   W.FootJointPath(sk, curve, plan.heading, f)) for f in (0, 1))
    pelvis = W.pelvis_path(sk, cfg, plan)
    t = np.concatenate([pelvis.xy, W.pelvis_height(sk, cfg, plan, pelvis, feet)[:, None]], axis=1)
    return sk, plan, pelvis, t, feet, W.preswing_heel_rise(sk, plan, pelvis, t, feet)


def _knee(sk, pelvis, t, fm, f):
    u1, u2 = sk.rest[KNEES[f]] - sk.rest[HIPS[f]], sk.rest[ANKLES[f]] - sk.rest[KNEES[f]]
    hip = t + np.einsum("tij,j->ti", pelvis.R, sk.rest[HIPS[f]])
    return np.rad2deg(knee_angle_for_distance(u1, u2, np.linalg.norm(hip - fm.ankle, axis=-1)))


def _rockers(fm):
    pitch = np.arctan2(-fm.foot_R[:, 2, 0], fm.foot_R[:, 2, 2])
    roll = fm.contact & (pitch > 1e-3)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], roll.astype(int), [0]])))
    return [np.arange(a, b) for a, b in zip(edges[::2], edges[1::2])]


def test_the_toes_stay_where_they_are_planted(stages):
    sk, _, _, _, before, after = stages
    for f in (0, 1):
        c = before[f].contact
        p0 = before[f].ankle[c] + np.einsum("tij,j->ti", before[f].foot_R[c], sk.toe)
        p1 = after[f].ankle[c] + np.einsum("tij,j->ti", after[f].foot_R[c], sk.toe)
        assert np.abs(p1 - p0).max() < 1e-9
        assert (after[f].contact == c).all()


def test_the_trailing_knee_no_longer_straightens_before_toe_off(stages):
    sk, _, pelvis, t, before, after = stages
    drops = {"before": [], "after": []}
    for f in (0, 1):
        for name, fm in (("before", before[f]), ("after", after[f])):
            k = _knee(sk, pelvis, t, fm, f)
            for r in _rockers(before[f])[1:]:                     # the steady steps' toe rockers
                kr = k[r][int(np.argmin(k[r])):]                  # from the knee's minimum to toe-off
                drops[name].append(float((np.maximum.accumulate(kr) - kr).max()))
    assert max(drops["before"]) > 5.0                             # the planned roll alone re-extends the knee
    # measured at 1.4 m/s: up to 11 deg before, up to 3.4 after (the hip outruns the toes in the last frames)
    assert max(drops["after"]) <= 4.0
    assert sum(drops["after"]) <= sum(drops["before"]) / 3.0


def test_the_swinging_foot_leaves_the_rocker_without_a_jump(stages):
    _, _, _, _, before, after = stages
    for f in (0, 1):
        step_b = np.linalg.norm(np.diff(before[f].ankle, axis=0), axis=-1).max()
        step_a = np.linalg.norm(np.diff(after[f].ankle, axis=0), axis=-1).max()
        assert step_a <= step_b + 0.01
