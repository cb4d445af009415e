"""Sit-to-stand balance figures (demos_ros.core.eval.transfer) on constructed joint tracks."""
from __future__ import annotations

import numpy as np
import pytest

from demos_ros.core.eval.checks import EvalInputError
from demos_ros.core.eval.transfer import (
    ANKLES, FEET, HIPS, NECK, PELVIS, body_heading, foot_support, seat_off_frame, seat_off_from_contact,
    sit_to_stand, trunk_lean,
)


def rise_track(yaw=0.0, lean_deg=(0.0, 40.0, 0.0), pelvis_x=(-0.35, 0.02, 0.0), T=61, seat_off=30):
    """A body facing ``yaw`` whose trunk lean and pelvis move piecewise linearly through the
    three values at frames 0, ``seat_off`` and T-1; the pelvis rises only after seat-off;
    ankles at x = 0, balls of the feet at x = 0.14 (body frame)."""
    f = np.arange(T)
    key = [0, seat_off, T - 1]
    lean = np.deg2rad(np.interp(f, key, lean_deg))
    px = np.interp(f, key, pelvis_x)
    pz = np.where(f <= seat_off, 0.55, 0.55 + 0.4 * (f - seat_off) / (T - 1 - seat_off))
    j = np.zeros((T, 22, 3))
    j[:, PELVIS] = np.stack([px, np.zeros(T), pz], 1)
    j[:, HIPS[0]] = j[:, PELVIS] + [0.0, 0.09, -0.08]
    j[:, HIPS[1]] = j[:, PELVIS] + [0.0, -0.09, -0.08]
    j[:, NECK] = j[:, PELVIS] + 0.5 * np.stack([np.sin(lean), np.zeros(T), np.cos(lean)], 1)
    for s, y in ((0, 0.1), (1, -0.1)):
        j[:, ANKLES[s]] = [0.0, y, 0.08]
        j[:, FEET[s]] = [0.14, y, 0.02]
    c, s_ = np.cos(yaw), np.sin(yaw)
    Rz = np.array([[c, -s_, 0], [s_, c, 0], [0, 0, 1]])
    return j @ Rz.T


@pytest.mark.parametrize("yaw", [0.0, 2.0, -2.5])
def test_heading_and_lean_follow_the_body_whatever_its_yaw(yaw):
    j = rise_track(yaw)
    h = body_heading(j)
    np.testing.assert_allclose(h, np.broadcast_to([np.cos(yaw), np.sin(yaw)], h.shape), atol=1e-9)
    lean = trunk_lean(j)
    np.testing.assert_allclose(lean[[0, 30, 60]], [0.0, 40.0, 0.0], atol=1e-6)


def test_backward_lean_is_negative():
    j = rise_track(lean_deg=(0.0, -10.0, 0.0))
    assert trunk_lean(j)[30] == pytest.approx(-10.0)


def test_seat_off_is_where_the_height_leaves_the_seat_for_good():
    z = np.r_[np.full(10, 0.5), 0.515, 0.5, np.linspace(0.5, 0.9, 20)]   # a 1.5 cm wobble first
    k = seat_off_frame(z, rise=0.01)
    assert z[k] > 0.51 and (z[k:] > 0.51).all() and k > 11
    with pytest.raises(EvalInputError, match="never rises"):
        seat_off_frame(np.full(10, 0.5))


def test_seat_off_from_a_planned_gluteus_contact():
    assert seat_off_from_contact([True, True, True, False, False]) == 3
    with pytest.raises(EvalInputError, match="never leaves"):
        seat_off_from_contact([True, True])
    with pytest.raises(EvalInputError, match="starting seated"):
        seat_off_from_contact([False, True])


def test_foot_support_spans_heel_to_toe_along_the_heading():
    j = rise_track(yaw=1.0)
    sup = foot_support(j[:, list(ANKLES + FEET)], body_heading(j))
    np.testing.assert_allclose(sup, np.broadcast_to([0.0, 0.14], sup.shape), atol=1e-9)


def test_balanced_rise_is_within_the_support_and_an_upright_one_is_not():
    good = sit_to_stand(rise_track(yaw=0.7), 30)
    assert good.within_support and good.pelvis_ahead_of_heel == pytest.approx(0.02)
    assert good.lean_at_seat_off_deg == pytest.approx(40.0)
    assert good.peak_lean_deg == pytest.approx(40.0) and good.peak_lean_after_seat_off_s == 0.0
    # the generator's old rise: trunk upright at seat-off, pelvis 0.3 m behind the ankles,
    # the lean peaking mid-rise
    j = rise_track(lean_deg=(0.0, 2.0, 0.0), pelvis_x=(-0.35, -0.3, 0.0))
    j[:, NECK] = j[:, PELVIS] + np.stack([0.5 * np.sin(np.deg2rad(26.0 * np.sin(np.pi * np.clip(
        (np.arange(61) - 30) / 30, 0, 1)))), np.zeros(61), np.full(61, 0.45)], 1)
    bad = sit_to_stand(j, 30)
    assert not bad.within_support and bad.pelvis_ahead_of_heel == pytest.approx(-0.3)
    assert bad.lean_at_seat_off_deg < 5.0 and bad.peak_lean_after_seat_off_s > 0.3


def test_shape_errors_name_the_argument():
    with pytest.raises(EvalInputError, match="joints"):
        trunk_lean(np.zeros((5, 10, 3)))
    with pytest.raises(EvalInputError, match="seat_off"):
        sit_to_stand(rise_track(), 99)
