"""Gait measures (demos_ros.core.eval.gait) on synthetic joint tracks whose answers are known."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from demos_ros.core.eval.gait import (
    ANKLE, HIP, KNEE, PELVIS, SPINE1, TOE, GaitError, GaitEvents, foot_pitch, gait_events, jerk_p95,
    knee_angles, measure_gait,
)

FPS = 30.0
STRIDE = 33.0                   # frames per stride (109.1 steps/min)
L1, L2, FOOT = 0.42, 0.40, 0.14  # thigh, shank, ankle-to-toe lengths
FLAT = 20.0                     # deg, the flat foot's ankle-above-toe declination
KNEE_KEYS = ([0.0, 0.12, 0.40, 0.60, 0.72, 0.95, 1.0], [5.0, 18.0, 3.0, 40.0, 62.0, 3.0, 5.0])
THIGH_KEYS = ([0.0, 0.50, 0.85, 1.0], [25.0, -10.0, 28.0, 25.0])
PITCH_KEYS = ([0.0, 0.10, 0.45, 0.62, 0.75, 0.90, 0.97, 1.0], [-25.0, 0.0, 0.0, 65.0, 20.0, 0.0, -25.0, -25.0])
TO_PHASE = 0.62


def smooth(phi, keys):
    """Monotone cubic through (phase, value) keys: its extrema are the keys' own values."""
    return PchipInterpolator(*keys)(phi)


def unit(a_deg):
    a = np.deg2rad(a_deg)
    return np.stack([np.sin(a), np.zeros_like(a), -np.cos(a)], -1)


def synthetic_walk(T=330, v=1.2, knee_keys=KNEE_KEYS, sway=0.04, strides=None, pitch_keys=PITCH_KEYS):
    """(T, 55, 3) joints walking along +x with known knee, foot and pelvis curves, and its events.

    ``strides``: stride durations (frames) of consecutive cycles (default all STRIDE).
    """
    t = np.arange(T, dtype=np.float64)
    strides = np.full(30, STRIDE) if strides is None else np.asarray(strides, dtype=np.float64)
    hs_left = 5.0 + np.concatenate([[0.0], np.cumsum(strides)])
    J = np.zeros((T, 55, 3))
    J[:, PELVIS] = np.stack([v * t / FPS, np.zeros(T), np.full(T, 0.95)], -1)
    hs, to = [], []
    for f, side in ((0, 1.0), (1, -1.0)):
        strikes = hs_left + (0.0 if f == 0 else 0.5 * strides[0])
        cyc = np.interp(t, strikes, np.arange(len(strikes)), left=np.nan)
        cyc = np.where(np.isnan(cyc), (t - strikes[0]) / strides[0], cyc)      # before the first strike
        phi = np.mod(cyc, 1.0)
        if f == 0:
            J[:, PELVIS, 1] = 0.5 * sway * np.sin(2 * np.pi * phi)
        hip = J[:, PELVIS] + np.array([0.0, side * 0.09, -0.08])
        a, k = smooth(phi, THIGH_KEYS), smooth(phi, knee_keys)
        J[:, HIP[f]] = hip
        J[:, KNEE[f]] = hip + L1 * unit(a)
        J[:, ANKLE[f]] = J[:, KNEE[f]] + L2 * unit(a - k)
        p = np.deg2rad(smooth(phi, pitch_keys) + FLAT)
        J[:, TOE[f]] = J[:, ANKLE[f]] + FOOT * np.stack([np.cos(p), np.zeros(T), -np.sin(p)], -1)
        hs.append(strikes[strikes < T - 1])
        to.append((strikes + TO_PHASE * np.append(strides, STRIDE)[:len(strikes)])[:len(hs[-1])])
    J[:, SPINE1] = J[:, PELVIS] + np.array([0.0, 0.0, 0.1])
    return J, GaitEvents(tuple(hs), tuple(to))


def test_knee_angle_is_the_angle_between_thigh_and_shank_lines():
    k = np.array([0.0, 5.0, 30.0, 65.0])
    J = np.zeros((4, 55, 3))
    J[:, HIP] = [0.0, 0.0, 1.0]
    J[:, KNEE] = J[:, HIP] + L1 * unit(np.full(4, 20.0))[:, None]
    J[:, ANKLE] = J[:, KNEE] + L2 * unit(20.0 - k)[:, None]
    np.testing.assert_allclose(knee_angles(J), np.stack([k, k], -1), atol=1e-9)


def test_foot_pitch_is_the_ankle_to_toe_elevation():
    p = np.array([-30.0, 0.0, 45.0, 80.0])
    J = np.zeros((4, 55, 3))
    J[:, TOE] = FOOT * np.stack([np.cos(np.deg2rad(p)), 0 * p, -np.sin(np.deg2rad(p))], -1)[:, None]
    np.testing.assert_allclose(foot_pitch(J), np.stack([p, p], -1), atol=1e-9)


def test_foot_pitch_in_the_walks_sagittal_plane_goes_on_past_vertical():
    p = np.array([30.0, 85.0, 100.0, 110.0])               # heel up, the last two with the ankle ahead of the ball
    J = np.zeros((4, 55, 3))
    J[:, TOE] = FOOT * np.stack([np.cos(np.deg2rad(p)), 0 * p, -np.sin(np.deg2rad(p))], -1)[:, None]
    np.testing.assert_allclose(foot_pitch(J, 0.0), np.stack([p, p], -1), atol=1e-9)
    np.testing.assert_allclose(foot_pitch(J)[:, 0], [30.0, 85.0, 80.0, 70.0], atol=1e-9)   # unsigned: folds back
    # walking along +y, the same foot turned with the walk
    Jy = J.copy()
    Jy[:, TOE, 0], Jy[:, TOE, 1] = -J[:, TOE, 1], J[:, TOE, 0]
    np.testing.assert_allclose(foot_pitch(Jy, np.pi / 2), np.stack([p, p], -1), atol=1e-9)


def test_heel_rise_past_vertical_is_measured_not_folded():
    # flat foot at 20 deg, 80 deg of heel rise at toe-off: the ankle-toe line stands at 100 deg
    keys = (PITCH_KEYS[0], [-25.0, 0.0, 0.0, 80.0, 20.0, 0.0, -25.0, -25.0])
    J, ev = synthetic_walk(v=1.2, pitch_keys=keys)
    # (between frames the pitch is interpolated linearly: the sharp peak reads ~1 deg low; folded it read ~60)
    assert measure_gait(J, 0.0, FPS, events=ev).heel_rise_toe_off == pytest.approx(80.0, abs=1.5)


def test_jerk_of_a_cubic_is_six_times_its_coefficient():
    t = np.arange(40) / FPS
    x = np.stack([2.0 * t ** 3, np.zeros_like(t), np.zeros_like(t)], -1)
    assert jerk_p95(x, FPS) == pytest.approx(12.0, rel=1e-6)


def test_zeni_events_find_the_fore_aft_extrema_to_a_fraction_of_a_frame():
    J, truth = synthetic_walk()
    ev = gait_events(J, 0.0, FPS)
    for f in (0, 1):
        hs = ev.heel_strike[f]
        ankle_ahead = J[:, ANKLE[f], 0] - J[:, PELVIS, 0]
        # the analytic maximum of the ankle's lead: the thigh flexes most at 85 %, the knee extends after
        want = truth.heel_strike[f]
        near = want[np.argmin(np.abs(want[:, None] - hs[None]), axis=0)]
        assert len(hs) >= 8
        assert np.all(np.abs(hs - near) < 0.12 * STRIDE)           # one event per stride, near each strike
        assert np.std(np.diff(hs)) < 0.05                          # stride times to a twentieth of a frame
        assert np.mean(np.diff(hs)) == pytest.approx(STRIDE, abs=0.02)
        assert ankle_ahead[int(round(hs[3]))] == pytest.approx(ankle_ahead.max(), abs=2e-3)


def test_measures_of_a_known_walk():
    J, ev = synthetic_walk(v=1.2)
    m = measure_gait(J, 0.0, FPS, events=ev)
    assert m.knee_heel_strike == pytest.approx(5.0, abs=0.5)
    assert m.knee_loading_peak == pytest.approx(18.0, abs=1.0)       # peaks between frames
    assert m.knee_loading_peak_pct == pytest.approx(12.0, abs=1.0)
    assert m.knee_midstance_min == pytest.approx(3.0, abs=1.0)
    assert m.knee_swing_peak == pytest.approx(62.0, abs=1.0)
    assert m.knee_swing_peak_pct == pytest.approx(72.0, abs=1.0)
    assert m.knee_reextension == pytest.approx(0.0, abs=0.2)     # monotone push-off
    assert m.knee_at_90 == pytest.approx(smooth(0.9, KNEE_KEYS), abs=0.5)
    assert m.heel_rise_toe_off == pytest.approx(65.0, abs=1.0)
    assert m.toe_lift_heel_strike == pytest.approx(25.0, abs=1.5)   # right strikes fall between frames
    assert m.stance_pct == pytest.approx(100 * TO_PHASE, abs=0.5)
    assert m.cadence == pytest.approx(2 * 60 * FPS / STRIDE, rel=1e-3)
    assert m.speed == pytest.approx(1.2, rel=1e-3)
    assert m.stride_length == pytest.approx(1.2 * STRIDE / FPS, rel=1e-3)
    assert m.sway == pytest.approx(0.04, rel=0.02)
    assert m.stride_time_cv == pytest.approx(0.0, abs=1e-6)
    assert m.knee_peak_lr_diff == pytest.approx(0.0, abs=0.3)


def test_a_knee_that_re_extends_before_toe_off_is_reported():
    keys = ([0.0, 0.12, 0.40, 0.50, 0.56, 0.72, 0.95, 1.0], [5.0, 18.0, 3.0, 30.0, 22.0, 62.0, 3.0, 5.0])
    J, ev = synthetic_walk(knee_keys=keys)
    assert measure_gait(J, 0.0, FPS, events=ev).knee_reextension == pytest.approx(8.0, abs=0.5)


def test_stride_time_variation_is_measured_from_the_detected_strikes():
    rng = np.random.default_rng(0)
    strides = STRIDE * (1.0 + 0.03 * rng.standard_normal(12))
    J, _ = synthetic_walk(T=int(5 + strides.sum()) + 20, strides=strides)
    m = measure_gait(J, 0.0, FPS)
    kept = strides[1:-2]                                          # the cycles left after trimming, roughly
    assert m.stride_time_cv == pytest.approx(100 * np.std(kept, ddof=1) / kept.mean(), abs=0.6)
    assert m.stride_time_cv > 1.5


def test_a_walk_too_short_to_measure_says_so():
    J, _ = synthetic_walk(T=70)
    with pytest.raises(GaitError, match="longer walk"):
        measure_gait(J, 0.0, FPS)
