"""Walking like people: smooth planned paths, turning on the spot, counter-rotating trunk, swinging arms."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.body.sequence import forward_frames
from demos_ros.core.constants import FPS
from demos_ros.core.eval.travel import wrap_angle
from demos_ros.core.eval.upper_body import upper_body_figures
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.skeleton import L_SHOULDER, NECK, SPINE1, SPINE2, SPINE3, Skeleton
from demos_ros.core.procedural.stand import stand_at
from demos_ros.core.procedural.turn import turn_on_spot, turn_steps
from demos_ros.core.procedural.generator import RELAXED_HANDS
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.walk import PathCurve, arm_swing, walk_track
from demos_ros.core.rotations import yaw_of_matrix
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.world.planner import fillet, round_corners

torch.set_num_threads(1)
CFG = MotionConfig()


@pytest.fixture(scope="module")
def model():
    return BodyModel.from_config()


@pytest.fixture(scope="module")
def sk(model):
    return Skeleton.from_model(model, np.zeros(model.num_betas), part_vertex_ids(model))


def line(a, b, n=31):
    return np.linspace(a, b, n)


# ------------------------------------------------------------------- planner corners
def test_fillet_is_an_arc_tangent_to_both_segments():
    a, p, b = np.array([0.0, 0.0]), np.array([2.0, 0.0]), np.array([2.0, 2.0])
    arc = fillet(a, p, b, 0.5)
    np.testing.assert_allclose(arc[0], [1.5, 0.0], atol=1e-9)             # tangent points 0.5 m from p
    np.testing.assert_allclose(arc[-1], [2.0, 0.5], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(arc - [1.5, 0.5], axis=1), 0.5, atol=1e-9)   # centre, radius
    short = fillet(a, p, np.array([2.0, 0.4]), 0.5)                        # limited to half the short segment
    np.testing.assert_allclose(short[-1], [2.0, 0.2], atol=1e-9)
    assert fillet(a, p, np.array([4.0, 0.0]), 0.5).shape == (1, 2)          # straight on: the vertex alone


class _Grid:
    """A 10 x 10 m floor grid of 5 cm cells at the origin, with the grid methods the planner calls."""
    resolution = 0.05

    def cell_of(self, xy):
        return np.floor(np.asarray(xy) / self.resolution).astype(int)[:, ::-1]   # (row = y, col = x)

    def inside(self, ij):
        return np.all((ij >= 0) & (ij < 200), axis=1)


def test_round_corners_keeps_to_free_space_and_shrinks_the_arc_where_it_must():
    g = _Grid()
    pts = np.array([[1.0, 1.0], [3.5, 1.0], [3.5, 6.0]])                  # a left turn at (3.5, 1)
    free = np.ones((200, 200), bool)
    wide = round_corners(free, g, pts, 0.6)
    free[22:25, 65:68] = False                                            # an obstacle on the 0.6 m arc
    tight = round_corners(free, g, pts, 0.6)
    cut = lambda q: np.linalg.norm(q - [3.5, 1.0], axis=1).min()          # noqa: E731
    assert cut(wide) == pytest.approx(0.6 * (np.sqrt(2.0) - 1.0), abs=0.01)   # the full 0.6 m arc
    assert len(tight) > 3 and cut(tight) == pytest.approx(0.3 * (np.sqrt(2.0) - 1.0), abs=0.01)   # halved
    ij = g.cell_of(tight)
    assert free[ij[:, 0], ij[:, 1]].all()
    free[15:30, 60:75] = False                                            # no arc fits: the corner stays
    np.testing.assert_allclose(round_corners(free, g, pts, 0.6), pts)


def test_path_curve_turns_a_corner_smoothly_and_keeps_its_ends():
    xy = np.vstack([line([0.0, 0.0], [2.0, 0.0]), line([2.0, 0.0], [2.0, 2.0])[1:]])
    curve = PathCurve(xy, np.zeros(len(xy)), smoothing=0.1)
    np.testing.assert_allclose(curve.at(np.array([0.0, curve.length])), [[0.0, 0.0], [2.0, 2.0]], atol=1e-9)
    s = np.arange(0.0, curve.length, 0.01)
    p = curve.at(s)
    d = np.diff(p, axis=0)
    heading = np.rad2deg(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))        # (N-1,) deg, per 1 cm of path
    turning = s[1:][(heading > 10.0) & (heading < 80.0)]
    assert turning.max() - turning.min() > 0.12                           # a kinked polyline turns at once
    assert np.abs(p[s < 1.5, 1]).max() < 1e-6                             # the straight part stays straight
    assert np.linalg.norm(p - [2.0, 0.0], axis=1).min() < 0.1              # the corner is cut only a little


# ------------------------------------------------------------------- turning on the spot
@pytest.mark.parametrize("deg, steps", [(40.0, 2), (100.0, 3), (-170.0, 5)])
def test_turn_steps_lead_with_the_foot_on_the_turns_side(deg, steps):
    foot, share = turn_steps(CFG, np.deg2rad(deg))
    assert len(foot) == steps
    assert foot[0] == (0 if deg > 0 else 1)
    assert np.all(foot[1:] != foot[:-1]) and share[-1] == share[-2] == 1.0


def test_turn_on_the_spot_plants_the_stance_feet_and_ends_facing_the_new_yaw(sk):
    stand = stand_at(sk, np.array([1.0, 2.0]), 0.3, 0.0)
    tr, end = turn_on_spot(sk, CFG, stand, 0.3 + np.deg2rad(150.0))
    assert end.yaw == pytest.approx(0.3 + np.deg2rad(150.0))
    assert float(wrap_angle(yaw_of_matrix(tr.R[-1:])[0] - end.yaw)) == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(tr.ankle[-1], end.feet, atol=1e-9)
    np.testing.assert_allclose(tr.ankle[0], stand.feet, atol=1e-9)
    planted = tr.contact[1:, :2] & tr.contact[:-1, :2]                     # (T-1, 2)
    slide = np.linalg.norm(np.diff(tr.ankle, axis=0), axis=-1)             # (T-1, 2)
    assert slide[planted].max() < 1e-9
    assert np.linalg.norm(tr.t[:, :2] - stand.pelvis_xy(sk), axis=1).max() < 0.05   # on the spot
    assert (tr.states == AnchorState.LOCOMOTION).any() and tr.states[0] == AnchorState.IDLE


def track_facing_error(track):
    """(M,) deg between the pelvis yaw and its direction of travel, frames faster than 0.3 m/s."""
    v = np.gradient(track.t[:, :2], axis=0) * FPS
    fast = np.linalg.norm(v, axis=1) > 0.3
    err = wrap_angle(yaw_of_matrix(track.R) - np.arctan2(v[:, 1], v[:, 0]))
    return np.rad2deg(np.abs(err))[fast]


def test_a_walk_turns_on_the_spot_then_walks_forwards_then_turns_to_the_end_yaw(sk):
    stand = stand_at(sk, np.zeros(2), np.pi, 0.0)                          # facing away from the path
    xy = stand.pelvis_xy(sk) + line([0.0, 0.0], [3.0, 0.0])
    tr, end = walk_track(sk, CFG, stand, xy, np.zeros(len(xy)), 1.3, end_yaw=np.pi / 2)
    err = track_facing_error(tr)
    assert len(err) > 30 and err.max() < 30.0
    assert float(wrap_angle(end.yaw - np.pi / 2)) == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(end.pelvis_xy(sk), xy[-1], atol=1e-6)      # stepped back onto the path end
    np.testing.assert_allclose(tr.t[-1, :2], xy[-1], atol=1e-6)
    assert float(wrap_angle(yaw_of_matrix(tr.R[-1:])[0] - np.pi / 2)) == pytest.approx(0.0, abs=1e-3)


# ------------------------------------------------------------------- upper body
def walk_joints(model, sk, speed, cfg=CFG, arm_swing_scale=None):
    """World joints (T, 55, 3) of a 6 m straight walk along +x."""
    stand = stand_at(sk, np.zeros(2), 0.0, 0.0)
    xy = stand.pelvis_xy(sk) + line([0.0, 0.0], [6.0, 0.0], 61)
    tr, _ = walk_track(sk, cfg, stand, xy, np.zeros(len(xy)), speed)
    local, _ = solve_track(tr, sk)
    hands = np.broadcast_to(RELAXED_HANDS, (len(tr), *RELAXED_HANDS.shape)).copy()
    return forward_frames(model, tr.t, tr.R, sk.betas, to_smplx_body_pose(local), hands, vertices=False)["joints"]


def test_a_straight_walk_counter_rotates_its_trunk_and_swings_elbows_and_wrists(model, sk):
    f = upper_body_figures(walk_joints(model, sk, 1.3))
    assert f["rotation_correlation"] < -0.5
    assert 5.0 <= f["shoulder_rotation_deg"] <= 23.0
    assert f["elbow_range_deg"] >= 12.0
    assert 0.3 <= f["wrist_swing_m"] <= 0.45


def test_arm_swing_scale_scales_the_swing_and_the_neck_undoes_the_trunk_rotation():
    F = 90
    cycles = np.arange(F) / 30.0
    pelvis = SimpleNamespace(amp=np.ones(F), rot=np.deg2rad(4.0) * -np.cos(2 * np.pi * cycles))
    t = np.zeros((F, 3))
    full = arm_swing(CFG, pelvis, cycles, t)
    half = arm_swing(CFG, pelvis, cycles, t, arm_swing_scale=0.5)
    none = arm_swing(CFG, pelvis, cycles, t, arm_swing_scale=0.0)

    def swing(local):                                   # shoulder flexion angle about the lateral axis
        G = local[:, L_SHOULDER]
        return np.arctan2(G[:, 0, 2], G[:, 2, 2])

    amp = np.ptp(swing(full))
    assert np.ptp(swing(half)) == pytest.approx(0.5 * amp, rel=0.05)
    assert np.ptp(swing(none)) < 1e-9
    trunk = sum(yaw_of_matrix(full[:, j]) for j in (SPINE1, SPINE2, SPINE3))   # (F,) spine twist on the pelvis
    shoulders = trunk + pelvis.rot                                              # shoulder line in the world
    assert np.corrcoef(shoulders, pelvis.rot)[0, 1] < -0.99                     # against the pelvis
    assert np.rad2deg(np.ptp(shoulders)) == pytest.approx(2 * CFG.thorax_rotation_deg, rel=0.05)
    head = shoulders + yaw_of_matrix(full[:, NECK])
    assert np.abs(head).max() < 1e-9                                            # the head faces the heading
