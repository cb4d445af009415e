"""Walking figures over constructed joint tracks: upper body (eval.upper_body) and travel (eval.travel)."""
from __future__ import annotations

import numpy as np
import pytest

from demos_ros.core.body.joints import JOINT_INDEX
from demos_ros.core.constants import FPS
from demos_ros.core.eval.checks import EvalInputError
from demos_ros.core.eval.travel import facing_error_deg, heading_change_deg, travel_figures
from demos_ros.core.eval.upper_body import elbow_angles, upper_body_figures

J = JOINT_INDEX
F_STRIDE = 0.9                        # Hz, strides per second


def body(path_xy, facing, pelvis_rot=None, shoulder_rot=None, arm_fwd=None, elbow=None):
    """(T, 55, 3) joints: pelvis on ``path_xy (T, 2)`` facing ``facing (T,)`` (rad), hips and
    shoulders turned by ``pelvis_rot`` / ``shoulder_rot`` (T,), arms hanging and swung forward by
    ``arm_fwd (T, 2)`` (rad, left/right), elbows flexed ``elbow (T, 2)`` (rad)."""
    T = len(path_xy)
    z = np.zeros(T)
    pelvis_rot = z if pelvis_rot is None else pelvis_rot
    shoulder_rot = z if shoulder_rot is None else shoulder_rot
    arm_fwd = np.zeros((T, 2)) if arm_fwd is None else arm_fwd
    elbow = np.zeros((T, 2)) if elbow is None else elbow
    j = np.zeros((T, 55, 3))
    j[:, J["pelvis"], :2], j[:, J["pelvis"], 2] = path_xy, 0.95

    def place(name, yaw, fwd, left, up):
        c, s = np.cos(yaw), np.sin(yaw)
        j[:, J[name], 0] = j[:, 0, 0] + c * fwd - s * left
        j[:, J[name], 1] = j[:, 0, 1] + s * fwd + c * left
        j[:, J[name], 2] = 0.95 + up

    for k, side in enumerate(("left", "right")):
        sgn = 1.0 - 2.0 * k
        place(f"{side}_hip", facing + pelvis_rot, 0.0, sgn * 0.09, -0.08)
        yaw = facing + shoulder_rot
        place(f"{side}_shoulder", yaw, 0.0, sgn * 0.18, 0.45)
        a, e = arm_fwd[:, k], elbow[:, k]
        place(f"{side}_elbow", yaw, 0.28 * np.sin(a), sgn * 0.18, 0.45 - 0.28 * np.cos(a))
        place(f"{side}_wrist", yaw, 0.28 * np.sin(a) + 0.25 * np.sin(a + e), sgn * 0.18,
              0.45 - 0.28 * np.cos(a) - 0.25 * np.cos(a + e))
        place(f"{side}_ankle", facing, 0.0, sgn * 0.09, -0.87)
    place("head", facing, 0.02, 0.0, 0.7)
    return j


def straight(T=180, speed=1.2):
    t = np.arange(T) / FPS
    return np.stack([speed * t, np.zeros(T)], -1), t


def gait(t, pelvis_deg=4.0, shoulder_deg=-6.0, arm_deg=18.0, elbow_deg=(25.0, 10.0)):
    w = np.sin(2 * np.pi * F_STRIDE * t)
    arm = np.deg2rad(arm_deg) * np.stack([w, -w], -1)
    el = np.deg2rad(elbow_deg[0]) + np.deg2rad(elbow_deg[1]) * np.stack([w, -w], -1)
    return dict(pelvis_rot=np.deg2rad(pelvis_deg) * w, shoulder_rot=np.deg2rad(shoulder_deg) * w,
                arm_fwd=arm, elbow=el)


# ------------------------------------------------------------------- upper body
def test_counter_rotating_shoulders_correlate_negatively_and_their_range_is_peak_to_peak():
    xy, t = straight()
    f = upper_body_figures(body(xy, np.zeros(len(t)), **gait(t)))
    assert f["rotation_correlation"] < -0.95
    assert f["shoulder_rotation_deg"] == pytest.approx(12.0, abs=1.0)
    assert f["pelvis_rotation_deg"] == pytest.approx(8.0, abs=1.0)


def test_shoulders_turning_with_the_pelvis_correlate_positively():
    xy, t = straight()
    f = upper_body_figures(body(xy, np.zeros(len(t)), **gait(t, shoulder_deg=3.0)))
    assert f["rotation_correlation"] > 0.95


def test_rotation_is_measured_against_the_heading_even_on_a_curve():
    T = 240
    t = np.arange(T) / FPS
    th = 1.2 * t / 3.0                                         # 3 m radius, 1.2 m/s
    xy = np.stack([3.0 * np.sin(th), 3.0 - 3.0 * np.cos(th)], -1)
    f = upper_body_figures(body(xy, th, **gait(t)))
    assert f["rotation_correlation"] < -0.9
    assert f["shoulder_rotation_deg"] == pytest.approx(12.0, abs=2.0)


def test_elbow_angle_is_the_geometric_flexion_and_its_range_is_found():
    xy, t = straight()
    j = body(xy, np.zeros(len(t)), **gait(t))
    el = np.rad2deg(elbow_angles(j))
    np.testing.assert_allclose(el[:, 0], 25.0 + 10.0 * np.sin(2 * np.pi * F_STRIDE * t), atol=1e-6)
    f = upper_body_figures(j)
    assert f["elbow_range_deg"] == pytest.approx(20.0, abs=0.5)
    assert f["elbow_mean_deg"] == pytest.approx(25.0, abs=1.0)


def test_wrist_swing_is_the_fore_aft_range_relative_to_the_pelvis():
    xy, t = straight()
    g = gait(t, shoulder_deg=0.0, elbow_deg=(0.0, 0.0))
    f = upper_body_figures(body(xy, np.zeros(len(t)), **g))
    assert f["wrist_swing_m"] == pytest.approx(2 * 0.53 * np.sin(np.deg2rad(18.0)), abs=0.01)
    still = upper_body_figures(body(xy, np.zeros(len(t))))
    assert still["wrist_swing_m"] < 1e-6 and still["elbow_range_deg"] < 1e-6


def test_upper_body_figures_need_a_walk():
    j = body(np.zeros((60, 2)), np.zeros(60))
    with pytest.raises(EvalInputError, match="never moves"):
        upper_body_figures(j)
    with pytest.raises(EvalInputError, match="axes"):
        upper_body_figures(np.zeros((60, 55)))


# ------------------------------------------------------------------- travel
def test_walking_forwards_faces_the_direction_of_travel():
    xy, t = straight()
    f = travel_figures(body(xy, np.zeros(len(t)), **gait(t)))
    assert f["facing_error_max_deg"] < 5.0
    assert f["facing_over_share"] == 0.0
    assert f["heading_change_max_deg"] < 0.1 and f["heading_kinks"] == 0
    assert f["moving_frames"] == len(t)


@pytest.mark.parametrize("offset_deg", [90.0, 180.0])
def test_walking_sideways_or_backwards_shows_as_facing_error(offset_deg):
    xy, t = straight()
    err = facing_error_deg(body(xy, np.full(len(t), np.deg2rad(offset_deg))))
    np.testing.assert_allclose(err, offset_deg, atol=1e-6)


def test_frames_slower_than_the_threshold_are_not_judged():
    T = 90
    xy = np.zeros((T, 2))
    xy[45:, 0] = 0.2 / FPS * np.arange(45)                      # creeping at 0.2 m/s, backwards-facing
    f = travel_figures(body(xy, np.full(T, np.pi)), min_speed=0.3)
    assert f["moving_frames"] == 0 and f["facing_error_max_deg"] == 0.0


def test_a_kink_in_the_path_is_one_large_heading_change():
    T, v = 120, 1.2
    s = v * np.arange(T) / FPS
    xy = np.where(s[:, None] < 1.5, np.stack([s, 0 * s], -1),
                  np.stack([1.5 + (s - 1.5) * np.cos(0.6), (s - 1.5) * np.sin(0.6)], -1))
    turn = heading_change_deg(body(xy, np.zeros(T)))
    assert turn.max() > 15.0                                    # 34 deg over two frames
    f = travel_figures(body(xy, np.zeros(T)))
    assert f["heading_kinks"] >= 1 and f["accel_max"] > 10.0


def test_a_round_turn_changes_heading_at_speed_over_radius():
    T, v, r = 150, 1.2, 2.0
    th = v * np.arange(T) / FPS / r
    xy = np.stack([r * np.sin(th), r - r * np.cos(th)], -1)
    f = travel_figures(body(xy, th))
    per_frame = np.rad2deg(v / r / FPS)
    assert f["heading_change_max_deg"] == pytest.approx(per_frame, rel=0.05)
    assert f["accel_p99"] == pytest.approx(v ** 2 / r, rel=0.05)
    assert f["facing_error_max_deg"] < 1.0
