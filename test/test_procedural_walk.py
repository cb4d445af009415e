"""Procedural walk stages on their own: footstep plan, swing profile, pelvis height."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.ik import distance_for_line_angle
from demos_ros.core.procedural.skeleton import ANKLES, HIPS, KNEES, L_ANKLE, R_ANKLE, Skeleton
from demos_ros.core.procedural.stand import stand_at
from demos_ros.core.procedural.style import GaitStyle
from demos_ros.core.procedural.walk import (
    MIDSTANCE, MIN_KNEE_STANCE, PREP, SIDE, SWING_PEAK_FACTOR, PathCurve, WalkError, heading_profile,
    SWAY_TRAVEL_TAN, pelvis_below, plan_footsteps, shape_for_peak, stance_knee_profile, sway_amplitude, sway_keys,
    swing_peak_factor,
    swing_profile, walk_track,
)

torch.set_num_threads(1)
CFG = MotionConfig()
SPEED = 1.3


@pytest.fixture(scope="module")
def sk():
    model = BodyModel.from_config()
    return Skeleton.from_model(model, np.zeros(model.num_betas), part_vertex_ids(model))


def straight(length=6.0, n=61):
    """(n, 2) path along +x from the origin, (n,) flat floor."""
    return np.stack([np.linspace(0.0, length, n), np.zeros(n)], -1), np.zeros(n)


def plan(sk, xy, z, first_foot=0, floor_fn=None, yaw0=0.0):
    curve = PathCurve(xy, z)
    heading = heading_profile(curve, yaw0, None)
    return curve, plan_footsteps(sk, CFG, curve, heading, SPEED, first_foot, floor_fn)


def steady_step(sk):
    """Metres per step of the cadence law for this body (dynamic similarity)."""
    leg = sk.leg_length / CFG.reference_leg_length
    return leg * float(CFG.step_length(SPEED / np.sqrt(leg)))


# ----------------------------------------------------------------- plan_footsteps
@pytest.mark.parametrize("first_foot", [0, 1])
def test_footprints_alternate_feet_starting_with_the_requested_one(sk, first_foot):
    _, fs = plan(sk, *straight(), first_foot=first_foot)
    steps = fs.foot[1:]
    assert steps[0] == first_foot
    assert np.all(steps[1:] != steps[:-1])                  # left, right, left, ...
    assert set(steps.tolist()) == {0, 1}


def test_footprints_lie_beside_a_straight_path_at_half_the_step_width(sk):
    xy, z = straight()
    _, fs = plan(sk, xy, z)
    n = len(fs.T) - 1
    moving = np.arange(1, n - 1)                             # before the closing pair
    np.testing.assert_allclose(fs.pos[moving, 1], SIDE[fs.foot[moving]] * 0.5 * CFG.step_width, atol=1e-9)
    # along the path: the flat-foot ankle sits at its arc length plus the rest ankle offset
    np.testing.assert_allclose(fs.pos[1:, 0], fs.x[1:] + sk.rest[L_ANKLE, 0], atol=1e-9)
    np.testing.assert_allclose(fs.pos[1:, 2], sk.ankle_height, atol=1e-12)
    np.testing.assert_allclose(fs.yaw[1:], 0.0, atol=1e-9)
    # the closing pair stands side by side at the path end, at the rest stance width
    assert fs.x[n - 1] == fs.x[n] == pytest.approx(6.0)
    assert fs.foot[n - 1] != fs.foot[n]
    rest_width = abs(sk.rest[L_ANKLE, 1] - sk.rest[R_ANKLE, 1])
    assert abs(fs.pos[n - 1, 1] - fs.pos[n, 1]) == pytest.approx(rest_width, abs=1e-9)


def test_step_lengths_follow_the_cadence_law_and_ramp_up_and_down(sk):
    _, fs = plan(sk, *straight(10.0, 101))
    n = len(fs.T) - 1
    ell = np.diff(fs.x)[: n - 1]                             # (n-1,) moving steps 1..n-1
    steady = steady_step(sk)
    assert np.all(ell > 0)
    assert np.all(ell <= steady + 1e-9)                      # never longer than the law's step
    middle = ell[CFG.accel_steps + 1: -CFG.accel_steps - 1]
    assert len(middle) >= 3
    np.testing.assert_allclose(middle, middle[0])            # one steady step length ...
    assert middle[0] > 0.9 * steady                          # ... close to the law's
    assert ell[0] < ell[1] < middle[0]                       # starting up
    assert ell[-1] < ell[-2] < middle[0]                     # slowing down
    assert fs.x[n] == pytest.approx(10.0)


def test_heel_strikes_follow_at_the_step_durations(sk):
    _, fs = plan(sk, *straight(10.0, 101))
    assert fs.T[0] == pytest.approx(PREP)
    np.testing.assert_allclose(np.diff(fs.T), fs.tau[1:])
    assert np.all(fs.tau[1:] > 0)
    n = len(fs.T) - 1
    cadence = 60.0 / fs.tau[n // 2]                          # steps per minute mid-walk
    assert 100.0 <= cadence <= 125.0


def test_footprints_stay_beside_a_turning_path(sk):
    radius, th = 2.0, np.linspace(0.0, np.pi / 2, 60)
    xy = np.stack([radius * np.sin(th), radius - radius * np.cos(th)], -1)   # left turn about (0, 2)
    curve, fs = plan(sk, xy, np.zeros(60))
    n = len(fs.T) - 1
    c, s = np.cos(fs.yaw), np.sin(fs.yaw)
    ax = sk.rest[L_ANKLE, 0]
    foot_on_path = fs.pos[:, :2] - ax * np.stack([c, s], -1)             # footprint minus its forward offset
    r = np.linalg.norm(foot_on_path - [0.0, radius], axis=1)
    # the left foot walks inside the turn, the right outside, each half a step width off the path
    np.testing.assert_allclose(r[1:n - 1], radius - fs.lat[1:n - 1], atol=0.02)
    assert np.all(fs.lat[1:n - 1] == SIDE[fs.foot[1:n - 1]] * 0.5 * CFG.step_width)


def kerb(edge, height):
    return lambda q: np.where(q[:, 0] > edge, height, 0.0)


def test_footprints_do_not_straddle_a_kerb(sk):
    xy, z = straight(4.0, 41)
    edge, height = 2.4, 0.15                                 # the level plan puts a foot across it
    floor_fn = kerb(edge, height)
    _, fs = plan(sk, xy, floor_fn(xy), floor_fn=floor_fn)
    heel = fs.pos[1:, 0] + sk.heel[0]
    tip = fs.pos[1:, 0] + sk.toe_tip[0]
    assert not np.any((heel < edge) & (tip > edge)), np.c_[heel, tip]
    # each foot stands on its own level
    on_kerb = heel > edge
    np.testing.assert_allclose(fs.pos[1:, 2], np.where(on_kerb, height, 0.0) + sk.ankle_height, atol=1e-9)


def test_stepping_up_a_kerb_takes_longer(sk):
    xy, _ = straight(4.0, 41)
    high, low = kerb(2.4, 0.15), kerb(2.4, 0.04)            # the same footprints, 15 vs 4 cm up
    _, fs_high = plan(sk, xy, high(xy), floor_fn=high)
    _, fs_low = plan(sk, xy, low(xy), floor_fn=low)
    np.testing.assert_array_equal(fs_high.x, fs_low.x)
    up = int(np.flatnonzero(fs_high.pos[:, 2] > sk.ankle_height + 0.1)[0])   # first foot on the kerb
    assert fs_high.tau[up] > 1.15 * fs_low.tau[up]
    np.testing.assert_array_equal(fs_high.tau[:up], fs_low.tau[:up])


# ----------------------------------------------------------------- swing_profile
def test_swing_profile_goes_from_lift_off_to_the_footprint_and_no_further():
    assert swing_profile(np.array([0.0]))[0] == 0.0
    assert swing_profile(np.array([1.0]))[0] == 1.0
    np.testing.assert_array_equal(swing_profile(np.array([-0.5, 1.5])), [0.0, 1.0])
    u = np.linspace(0.0, 1.0, 2001)
    m = swing_profile(u)
    assert np.all(np.diff(m) >= 0)                                   # never back
    np.testing.assert_allclose(m + swing_profile(1.0 - u), 1.0, atol=1e-9)   # as it lifts, so it lands


def test_swing_profile_starts_and_ends_at_rest_and_integrates_to_the_step():
    u = np.linspace(0.0, 1.0, 20001)
    m = swing_profile(u)
    v = np.gradient(m, u)                                            # (N,) speed, steps per swing
    assert v[0] < 0.01 and v[-1] < 0.01                              # at rest at lift-off and heel strike
    assert np.trapezoid(v, u) == pytest.approx(1.0, abs=1e-6)            # covers exactly one step
    # a flat top: the peak is SWING_PEAK_FACTOR above the mean speed (1), below minimum jerk's 1.875
    assert v.max() == pytest.approx(SWING_PEAK_FACTOR, rel=1e-3)
    assert 1.0 < SWING_PEAK_FACTOR < 1.5
    top = (u > 0.2) & (u < 0.8)
    np.testing.assert_allclose(v[top], SWING_PEAK_FACTOR, rtol=1e-3)


# ----------------------------------------------------------------- pelvis_below
def test_pelvis_below_never_rises_above_the_nominal_or_the_feasible_height():
    rng = np.random.default_rng(0)
    z_nom = 0.9 + 0.02 * np.sin(np.linspace(0, 12, 200))
    feasible = z_nom + rng.normal(0.0, 0.03, 200)
    feasible[rng.random(200) < 0.3] = np.inf                         # swing frames: no constraint
    z = pelvis_below(z_nom, feasible)
    assert z.shape == z_nom.shape
    assert np.all(z <= z_nom) and np.all(z <= feasible)


def test_pelvis_below_keeps_the_nominal_height_where_the_legs_reach():
    z_nom = 0.9 + 0.02 * np.sin(np.linspace(0, 12, 100))
    np.testing.assert_array_equal(pelvis_below(z_nom, z_nom + 0.05), z_nom)
    np.testing.assert_array_equal(pelvis_below(z_nom, np.full(100, np.inf)), z_nom)


def test_pelvis_below_dips_smoothly_around_a_short_deficit():
    z_nom = np.full(60, 0.9)
    feasible = np.full(60, np.inf)
    feasible[30] = 0.86                                              # one frame where a leg falls short
    z = pelvis_below(z_nom, feasible)
    assert z[30] == pytest.approx(0.86)
    assert np.all(z[27:34] < 0.9 - 0.01)                             # neighbours come down with it ...
    np.testing.assert_array_equal(z[:20], 0.9)                       # ... frames far away do not
    np.testing.assert_array_equal(z[41:], 0.9)
    assert np.abs(np.diff(z)).max() < 0.02                           # no jump into the dip


@pytest.mark.parametrize("drop", [0.0, 0.15])
def test_walking_pelvis_stays_within_reach_of_the_stance_feet(sk, drop):
    """The pelvis height of a walk (by pelvis_below) keeps every stance leg within its length
    (knee line angle at least MIN_KNEE_STANCE), on level floor and down a step."""
    xy, _ = straight(4.0, 41)

    def floor_fn(q):
        return np.where(q[:, 0] > 2.0, -drop, 0.0)

    z = floor_fn(xy)
    tr, _ = walk_track(sk, CFG, stand_at(sk, (0.0, 0.0), 0.0, 0.0), xy, z, 1.6, floor_fn=floor_fn)
    for f in (0, 1):
        reach = distance_for_line_angle(sk.rest[KNEES[f]] - sk.rest[HIPS[f]],
                                        sk.rest[ANKLES[f]] - sk.rest[KNEES[f]],
                                        np.array([MIN_KNEE_STANCE]))[0]
        hip = tr.t + np.einsum("tij,j->ti", tr.R, sk.rest[HIPS[f]])             # (F, 3)
        d = np.linalg.norm(hip - tr.ankle[:, f], axis=1)[tr.contact[:, f]]
        assert d.max() <= reach + 1e-6, (f, d.max() - reach)


def test_a_path_with_mismatched_heights_is_rejected():
    xy, _ = straight()
    with pytest.raises(WalkError, match="heights"):
        PathCurve(xy, np.zeros(3))


# ----------------------------------------------------------------- swing shape, speed, style
@pytest.mark.parametrize("shape", [0.0, 0.5, 1.0])
def test_front_loaded_swing_covers_the_step_and_peaks_at_its_factor(shape):
    u = np.linspace(0.0, 1.0, 20001)
    m = swing_profile(u, shape)
    v = np.gradient(m, u)
    assert m[0] == 0.0 and m[-1] == 1.0 and np.all(np.diff(m) >= 0)
    assert v[0] < 0.01 and v[-1] < 0.01
    assert v.max() == pytest.approx(float(swing_peak_factor(shape)), rel=1e-3)
    if shape > 0:
        assert swing_profile(np.array([0.75]), shape)[0] > swing_profile(np.array([0.75]), 0.0)[0]


def test_shape_for_peak_is_the_most_front_loaded_shape_under_a_peak_factor():
    top = float(swing_peak_factor(1.0))                      # the most front-loaded shape's factor
    assert SWING_PEAK_FACTOR < 1.25 < top
    f = np.array([1.0, SWING_PEAK_FACTOR, 1.25, 0.5 * (1.25 + top), 3.0])
    q = shape_for_peak(f)
    assert q[0] == 0.0 and q[1] == pytest.approx(0.0, abs=1e-9) and q[-1] == 1.0
    np.testing.assert_allclose(swing_peak_factor(q[2:4]), f[2:4], rtol=1e-9)


def test_steady_steps_walk_at_the_requested_speed(sk):
    _, fs = plan(sk, *straight(10.3, 104))                   # a length that does not fit whole steps
    n = len(fs.T) - 1
    ell, tau = np.diff(fs.x)[: n - 1], fs.tau[1:n]
    mid = slice(CFG.accel_steps + 1, -CFG.accel_steps - 1)
    np.testing.assert_allclose(ell[mid] / tau[mid], SPEED, rtol=1e-9)


def test_a_styled_walker_varies_its_steps_and_favours_one_leg(sk):
    xy, z = straight(20.0, 201)
    curve = PathCurve(xy, z)
    heading = heading_profile(curve, 0.0, None)
    style = GaitStyle(step_time_asymmetry=0.02, step_time_noise=0.03, noise_seed=1)
    fs = plan_footsteps(sk, CFG, curve, heading, SPEED, 0, style=style)
    base = plan_footsteps(sk, CFG, curve, heading, SPEED, 0)
    mid = np.arange(CFG.accel_steps + 2, len(fs.T) - CFG.accel_steps - 2)
    r = fs.tau[mid] / base.tau[mid]
    assert 0.015 < np.std(r) < 0.05                           # stride-to-stride variation
    left, right = r[fs.foot[mid] == 0], r[fs.foot[mid] == 1]
    assert left.mean() > right.mean()                        # left steps take longer


def test_stance_knee_profile_passes_through_its_keys():
    k = np.rad2deg(stance_knee_profile(CFG, np.array([0.0, 2 * CFG.knee_loading_at, MIDSTANCE, 0.9])))
    np.testing.assert_allclose(k[:3], [CFG.knee_heel_strike_deg, CFG.knee_loading_deg, CFG.knee_midstance_deg])
    assert k[3] == pytest.approx(CFG.knee_midstance_deg)


def test_slow_walkers_sway_more():
    a = [sway_amplitude(CFG, v) for v in (0.8, 1.3, 1.6)]
    assert a[1] == pytest.approx(CFG.pelvis_sway)
    assert a[0] > a[1] > a[2]
    assert sway_amplitude(CFG, 1.3, GaitStyle(sway_scale=1.2)) == pytest.approx(1.2 * CFG.pelvis_sway)


def test_sway_is_capped_only_where_it_would_turn_the_travel_off_the_path():
    tau = np.array([0.75, 0.6])
    slow = sway_keys(CFG, 0.5, tau, GaitStyle(sway_scale=1.25))
    np.testing.assert_allclose(slow, SWAY_TRAVEL_TAN * 0.5 * tau / 3.0)          # capped per step
    assert np.all(slow < sway_amplitude(CFG, 0.5, GaitStyle(sway_scale=1.25)))
    assert sway_keys(CFG, 1.3, np.array([0.55]))[0] == pytest.approx(CFG.pelvis_sway)   # normal walks: as before


def test_a_slow_walk_travels_along_its_path_not_crabwise(sk):
    # a 0.5 m/s walker of the widest sway style: uncapped, its travel swung 24 deg to either side
    # (capped: 17 deg, the cap's 15 plus the forward speed's dip within a step)
    xy, z = straight(8.0, 81)
    tr, _ = walk_track(sk, CFG, stand_at(sk, (0.0, 0.0), 0.0, 0.0), xy, z, 0.5, style=GaitStyle(sway_scale=1.25))
    v = np.gradient(tr.t[:, :2], axis=0) * 30.0
    moving = np.linalg.norm(v, axis=1) > 0.3
    off = np.rad2deg(np.abs(np.arctan2(v[moving, 1], v[moving, 0])))
    assert moving.sum() > 200
    assert off.max() < 20.0
