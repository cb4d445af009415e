"""Sit-to-stand (demos_ros.core.procedural.stand_up): its own motion, balanced over the feet at seat-off."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from demos_ros.core.eval.transfer import seat_off_frame, sit_to_stand
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.generator import MotionGenerator
from demos_ros.core.procedural.pose import solve_track
from demos_ros.core.procedural.sit import SeatedPose, seated_frame
from demos_ros.core.procedural.skeleton import Skeleton, forward_kinematics
from demos_ros.core.procedural.stand import Stand, standing_frame
from demos_ros.core.procedural.stand_up import stand_up_track
from demos_ros.core.procedural.track import Track
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig

torch.set_num_threads(1)
CFG = MotionConfig()


@pytest.fixture(scope="module")
def gen():
    return MotionGenerator.from_config()


def seated_pose(sk: Skeleton, yaw: float, feet_ahead: float = 0.45, edge: float = 0.3, seat: float = 0.45):
    """A body seated deep on a seat ``edge`` m deep in front of the pelvis, feet ``feet_ahead`` m ahead."""
    f = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-f[1], f[0]])
    t = np.array([1.0, 2.0, seat + sk.gluteus_drop])
    feet = np.stack([np.r_[t[:2] + feet_ahead * f + s * 0.1 * left, sk.ankle_height] for s in (1.0, -1.0)])
    return SeatedPose(t=t, yaw=yaw, stand=Stand(feet, np.array([yaw, yaw]), yaw, 0.0), height=seat,
                      gluteus_gap=0.0, edge=edge)


def world_joints(track: Track, sk: Skeleton) -> np.ndarray:
    """(T, 22, 3) world joints of a track (leg IK, skeleton forward kinematics)."""
    local, _ = solve_track(track, sk)
    _, p = forward_kinematics(sk.rest, local)                                  # (T, 22, 3) pelvis frame
    return track.t[:, None] + np.einsum("tij,tnj->tni", track.R, p - sk.rest[0])


def foot_points(track: Track, sk: Skeleton) -> np.ndarray:
    """(T, 4, 3) heel and toe tip of both (flat) feet."""
    pts = [track.ankle[:, f] + np.einsum("tij,j->ti", track.foot_R[:, f], off)
           for f in range(2) for off in (sk.heel, sk.toe_tip)]
    return np.stack(pts, axis=1)


@pytest.mark.parametrize("yaw,betas0", [(0.3, 0.0), (-2.0, -2.0), (2.5, 2.0)])
def test_stand_up_leans_and_brings_the_pelvis_over_the_feet_before_seat_off(gen, yaw, betas0):
    b = np.zeros(gen.model.num_betas)
    b[0] = betas0
    sk = Skeleton.from_model(gen.model, b, gen.parts)
    seated = seated_pose(sk, yaw)
    up, stand = stand_up_track(sk, CFG, seated, 1.9, 36.0, AnnotationConfig())
    tr = Track.concat([seated_frame(sk, seated), up])
    j = world_joints(tr, sk)
    off = seat_off_frame(j[:, 0, 2], rise=0.01)
    fig = sit_to_stand(j, off, foot_points(tr, sk))
    assert fig.lean_at_seat_off_deg >= 30.0, fig
    assert fig.within_support, fig
    assert 30.0 <= fig.peak_lean_deg <= 45.0
    assert abs(fig.peak_lean_after_seat_off_s) < 0.3              # the lean peaks around seat-off
    # smooth: no joint jumps, from the seated frame to the standing one it ends on
    step = np.linalg.norm(np.diff(j, axis=0), axis=-1).max()
    assert step < 0.05, step
    end = world_joints(Track.concat([Track(**{k: v[-1:] for k, v in up.__dict__.items()}),
                                     standing_frame(sk, CFG, stand)]), sk)
    assert np.abs(end[0] - end[1]).max() < 1e-6


def test_feet_are_drawn_back_one_after_the_other_then_stay_planted(gen):
    sk = Skeleton.from_model(gen.model, np.zeros(gen.model.num_betas), gen.parts)
    seated = seated_pose(sk, 0.7, feet_ahead=0.55, edge=0.25)
    up, stand = stand_up_track(sk, CFG, seated, 1.9, 38.0, AnnotationConfig())
    f = np.array([np.cos(0.7), np.sin(0.7)])
    moved = (seated.stand.feet[:, :2] - stand.feet[:, :2]) @ f
    assert (moved > 0.05).all()                                   # both feet moved back
    # heels just in front of the seat's front edge
    heel = (stand.feet[:, :2] - seated.t[:2]) @ f + sk.heel[0]
    assert np.all(heel > seated.edge) and np.all(heel < seated.edge + 0.06)
    lifted = ~up.contact[:, :2]                                   # (T, 2) a foot off the floor
    first = [np.flatnonzero(lifted[:, k]) for k in range(2)]
    assert first[0].size and first[1].size and first[0][0] < first[1][0]   # one after the other
    last_move = max(first[0][-1], first[1][-1])
    assert np.ptp(up.ankle[last_move + 1:], axis=0).max() < 1e-9     # planted from then on
    assert (up.contact[last_move + 1:, :2]).all()
    assert (up.states[:last_move + 1] == AnchorState.SITTING).all()  # seated while the feet move
    assert up.states[-1] == AnchorState.IDLE


def test_feet_already_under_the_knees_stay_put(gen):
    sk = Skeleton.from_model(gen.model, np.zeros(gen.model.num_betas), gen.parts)
    seated = seated_pose(sk, 0.0, feet_ahead=0.30, edge=0.3)
    up, stand = stand_up_track(sk, CFG, seated, 1.8, 36.0, AnnotationConfig())
    np.testing.assert_allclose(stand.feet, seated.stand.feet)
    assert up.contact[:, :2].all()                               # no foot is lifted
    assert np.ptp(up.ankle, axis=0).max() < 1e-9
