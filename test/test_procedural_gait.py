"""The procedural walk measured like motion capture (eval.gait): the issue's gait bounds."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.body.sequence import forward_frames
from demos_ros.core.eval.gait import measure_gait
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.skeleton import Skeleton
from demos_ros.core.procedural.stand import stand_at
from demos_ros.core.procedural.style import sample_style
from demos_ros.core.procedural.walk import walk_track

torch.set_num_threads(1)
SPEED = 1.2


@pytest.fixture(scope="module")
def gait():
    model = BodyModel.from_config()
    cfg = MotionConfig.from_config()
    sk = Skeleton.from_model(model, np.zeros(model.num_betas), part_vertex_ids(model))
    xy = np.stack([np.linspace(0.0, 14.0, 141), np.zeros(141)], -1)
    style = sample_style(cfg, np.random.default_rng(5))
    tr, _ = walk_track(sk, cfg, stand_at(sk, (0.0, 0.0), 0.0, 0.0), xy, np.zeros(141), SPEED, style=style)
    local, _ = solve_track(tr, sk)
    T = len(tr)
    J = forward_frames(model, tr.t, tr.R, sk.betas, to_smplx_body_pose(local), np.zeros((T, 2, 12)),
                       vertices=False)["joints"]
    m = measure_gait(J.astype(np.float64), 0.0, trim=2)
    print(m)
    return m


def test_the_knee_lands_nearly_straight_and_loads_with_a_wave(gait):
    assert gait.knee_heel_strike <= 10.0
    assert 10.0 <= gait.knee_loading_peak <= 25.0
    assert 8.0 <= gait.knee_loading_peak_pct <= 20.0
    assert gait.knee_midstance_min <= 8.0


def test_the_swing_knee_peaks_early_in_swing(gait):
    assert 58.0 <= gait.knee_swing_peak <= 70.0
    assert 68.0 <= gait.knee_swing_peak_pct <= 78.0


def test_the_foot_lands_heel_first(gait):
    assert gait.toe_lift_heel_strike >= 20.0


def test_the_foot_pushes_off_on_its_toes(gait):
    assert gait.heel_rise_toe_off >= 60.0


def test_the_walk_keeps_its_speed_and_varies_like_people(gait):
    assert gait.speed == pytest.approx(SPEED, rel=0.03)
    assert 1.5 <= gait.stride_time_cv <= 4.0
