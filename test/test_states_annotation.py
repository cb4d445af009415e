"""Anchor-state annotation and phase on synthetic part-vertex sequences with known answers.

The "body" here is four boxes of vertices (feet, gluteus, back) plus filler
vertices, moved by hand-written schedules, so the true state and phase of
every frame is known.  Sequences built with the body model are in
test_states_body.py.
"""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.config import ConfigError
from demos_ros.core.states import (
    AnchorState,
    AnnotationConfig,
    annotate,
    grid_sdf_distance,
    point_cloud_distance,
)
from demos_ros.core.states.annotation import AnnotationError, clean_anchor, fill_locomotion_gaps
from scene_clouds import box_surface_cloud, floor_cloud

FPS = 30.0
CFG = AnnotationConfig()
S = AnchorState


# --------------------------------------------------------------------------
# synthetic bodies and scenes
# --------------------------------------------------------------------------
def _box(size, n=(5, 3, 3)):
    """Vertices filling a box [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz]."""
    axes = [np.linspace(-s / 2, s / 2, k) if i < 2 else np.linspace(0, s, k)
            for i, (s, k) in enumerate(zip(size, n))]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


FOOT = _box((0.24, 0.09, 0.07))            # 45 vertices
GLUTEUS = _box((0.3, 0.2, 0.06), (5, 4, 2))
BACK_UPRIGHT = _box((0.05, 0.34, 0.45), (2, 5, 6))   # vertical slab, bottom at 0
BACK_FLAT = _box((0.45, 0.34, 0.04), (6, 5, 2))      # lying on its back
OTHER = _box((0.3, 0.3, 0.5), (3, 3, 3))              # torso/head filler, never used


class Body:
    """Assembles part vertices into one shuffled (T, V, 3) array with known part ids."""

    def __init__(self, seed=0):
        self.sizes = {"left_foot": len(FOOT), "right_foot": len(FOOT), "gluteus": len(GLUTEUS),
                      "back": len(BACK_UPRIGHT), "other": len(OTHER)}
        V = sum(self.sizes.values())
        self.perm = np.random.default_rng(seed).permutation(V)  # vertex order of the mesh
        start, self.parts = 0, {}
        for name, n in self.sizes.items():
            self.parts[name] = self.perm[start:start + n]
            start += n
        self.V = V

    def assemble(self, left, right, glute, back, other):
        """Each argument (T, n_part, 3) -> vertices (T, V, 3)."""
        T = left.shape[0]
        X = np.zeros((T, self.V, 3))
        for name, pts in zip(("left_foot", "right_foot", "gluteus", "back", "other"),
                             (left, right, glute, back, other)):
            X[:, self.parts[name]] = pts
        return X


def _static(pts, T, offset, rng=None, jitter=0.0):
    out = np.broadcast_to(pts + np.asarray(offset, float), (T,) + pts.shape).copy()
    if rng is not None and jitter:
        out += rng.normal(scale=jitter, size=out.shape)  # fitting/scan jitter
    return out


def _ease(u):
    return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))


def walk_sequence(C=36.0, stride=1.3, n_steps=8, idle_before=30, idle_after=30, lift=0.08):
    """Idle, then n_steps alternating steps (right first), then idle.

    Gait model: step period C/2 frames, swing 0.4 C, double support 0.1 C.
    Returns vertices, parts, ground-truth states and phase (phase 0 at left
    strikes, 0.5 at right strikes, linear in between and extrapolated at the
    first step with the same rate).
    """
    t_start = float(idle_before)                       # first toe-off (right)
    t_strike = t_start + 0.4 * C + 0.5 * C * np.arange(n_steps)  # strikes: R, L, R, L, ...
    foot_of = np.arange(n_steps) % 2                   # 1 = right, 0 = left  (R first)
    foot_of = 1 - foot_of
    # landing positions: half step, full strides, then a closing half step
    x_land = stride / 2 * np.arange(1, n_steps + 1)
    x_land[-1] = x_land[-2]  # last step closes the stance (feet side by side)
    T = int(np.ceil(t_strike[-1])) + idle_after
    t = np.arange(T, dtype=float)
    pos = {}
    for foot in (0, 1):
        strikes = t_strike[foot_of == foot]
        lands = x_land[foot_of == foot]
        # toe-off of this foot = strike of the other foot before its strike + 0.1 C (first: t_start)
        offs = strikes - 0.4 * C
        x = np.zeros(T)
        z = np.zeros(T)
        x_prev = 0.0
        for off, strike, land in zip(offs, strikes, lands):
            u = (t - off) / (strike - off)
            swing = (u > 0) & (u < 1)
            x = np.where(t >= strike, land, np.where(swing, x_prev + (land - x_prev) * _ease(u), x))
            z = np.where(swing, lift * np.sin(np.pi * np.clip(u, 0, 1)), z)
            x_prev = land
        pos[foot] = (x, z)
    body = Body()
    y_of = {0: 0.1, 1: -0.1}
    feet = {}
    for foot in (0, 1):
        x, z = pos[foot]
        feet[foot] = FOOT[None] + np.stack([x, np.full(T, y_of[foot]), z], -1)[:, None, :]
    pelvis_x = 0.5 * (pos[0][0] + pos[1][0])
    root = np.stack([pelvis_x, np.zeros(T), np.full(T, 0.9)], -1)[:, None, :]  # (T, 1, 3)
    X = body.assemble(feet[0], feet[1], GLUTEUS[None] + root - [0.1, 0, 0],
                      BACK_UPRIGHT[None] + root + [-0.15, 0, 0.2], OTHER[None] + root + [0, 0, 0.6])
    # ground truth
    states = np.full(T, S.IDLE, np.int8)
    states[(t >= t_start) & (t < t_strike[-1])] = S.LOCOMOTION
    u_ev = np.where(foot_of[0] == 0, 0.0, 0.5) + 0.5 * np.arange(n_steps)
    rate = 0.5 / (0.5 * C)
    u = np.interp(t, t_strike, u_ev)
    u = np.where(t < t_strike[0], u_ev[0] - rate * (t_strike[0] - t), u)
    phase = np.where(states == S.LOCOMOTION, np.mod(u, 1.0), 0.0)
    scene = point_cloud_distance(floor_cloud())
    return X, body.parts, scene, states, phase


def _circ_err(a, b):
    d = np.abs(np.mod(a - b, 1.0))
    return np.minimum(d, 1.0 - d)


def _report(name, ann, states_gt, phase_gt=None, mask=None):
    acc = float(np.mean(ann.states == states_gt))
    msg = f"[{name}] state accuracy {acc:.3f} over {len(states_gt)} frames"
    if phase_gt is not None:
        m = (states_gt == S.LOCOMOTION) & (ann.states == S.LOCOMOTION) if mask is None else mask
        err = _circ_err(ann.phase[m], phase_gt[m])
        msg += f"; phase error mean {err.mean():.4f} max {err.max():.4f} cycles over {m.sum()} frames"
        print(msg)
        return acc, err
    print(msg)
    return acc, None


# --------------------------------------------------------------------------
# scenarios with known answers
# --------------------------------------------------------------------------
def test_standing_still_is_idle():
    rng = np.random.default_rng(1)
    body, T = Body(), 60
    X = body.assemble(_static(FOOT, T, [0, 0.1, 0], rng, 0.002), _static(FOOT, T, [0, -0.1, 0], rng, 0.002),
                      _static(GLUTEUS, T, [-0.1, 0, 0.85]), _static(BACK_UPRIGHT, T, [-0.15, 0, 1.1]),
                      _static(OTHER, T, [0, 0, 1.5]))
    ann = annotate(X, point_cloud_distance(floor_cloud()), body.parts, CFG, FPS)
    acc, _ = _report("standing", ann, np.full(T, S.IDLE))
    assert acc == 1.0
    assert np.all(ann.phase == 0) and np.all(ann.omega == 0)
    assert ann.states.dtype == np.int8 and ann.phase.dtype == np.float32
    assert ann.anchored.shape == (T, 4) and ann.part_names == ("left_foot", "right_foot", "gluteus", "back")
    assert ann.part("left_foot").all() and not ann.part("gluteus").any()


def test_steady_walking_states_and_phase():
    X, parts, scene, states_gt, phase_gt = walk_sequence(C=36.0, n_steps=12)
    # the middle of the walk: partial strides at both ends of the window
    sl = slice(60, 60 + 150)
    ann = annotate(X[sl], scene, parts, CFG, FPS)
    acc, err = _report("steady walk C=36", ann, states_gt[sl], phase_gt[sl])
    # the window ends in double support (both feet down): with no later step
    # in view that is idle, so up to a few end frames may differ
    assert acc >= 0.97
    # the annotated stance start lags the true strike by 0.5-1.5 frames
    # (central differences see the last swing motion): 1 frame = 0.028 cycles
    assert err.mean() < 0.03 and err.max() < 0.05
    # omega: one cycle per stride of 36 frames
    loco = ann.states == S.LOCOMOTION
    np.testing.assert_allclose(np.median(ann.omega[loco]), 1 / 36.0, rtol=0.05)
    assert np.all(ann.phase >= 0) and np.all(ann.phase < 1)


@pytest.mark.parametrize("C", [30.0, 33.0, 45.0])
def test_walk_with_start_and_stop(C):
    X, parts, scene, states_gt, phase_gt = walk_sequence(C=C, n_steps=9, stride=1.2 * C / 36)
    ann = annotate(X, scene, parts, CFG, FPS)
    acc, err = _report(f"idle-walk-idle C={C}", ann, states_gt, phase_gt)
    assert acc >= 0.95
    # the phase is defined up to the annotation's view of the gait events;
    # within the steady part it must follow the true phase closely
    # (the stance-start lag is at most ~1.5 frames, 1.5 / C of a cycle)
    assert np.median(err) <= 1.5 / C and err.mean() < 0.05
    # phase and omega vanish outside locomotion; omega integrates the phase
    not_loco = ann.states != S.LOCOMOTION
    assert np.all(ann.phase[not_loco] == 0) and np.all(ann.omega[not_loco] == 0)
    loco = np.flatnonzero(ann.states == S.LOCOMOTION)
    seg = loco[(loco > loco[0])]
    recon = np.mod(ann.phase[loco[0]] + np.cumsum(ann.omega[seg]), 1.0)
    assert _circ_err(recon, ann.phase[seg]).max() < 1e-3


def test_phase_is_half_at_right_strikes_and_zero_at_left_strikes():
    C = 36.0
    X, parts, scene, states_gt, phase_gt = walk_sequence(C=C, n_steps=8)
    ann = annotate(X, scene, parts, CFG, FPS)
    lf, rf = ann.part("left_foot"), ann.part("right_foot")
    loco = ann.states == S.LOCOMOTION
    left_on = np.flatnonzero(lf[1:] & ~lf[:-1] & loco[1:]) + 1
    right_on = np.flatnonzero(rf[1:] & ~rf[:-1] & loco[1:]) + 1
    assert len(left_on) >= 3 and len(right_on) >= 3
    np.testing.assert_allclose(ann.phase[left_on], 0.0, atol=1e-6)
    np.testing.assert_allclose(ann.phase[right_on], 0.5, atol=1e-6)


def test_sitting_on_a_box():
    rng = np.random.default_rng(2)
    seat_lo, seat_hi = (1.0, -0.3, 0.0), (1.5, 0.3, 0.45)
    scene = point_cloud_distance(np.concatenate([floor_cloud(), box_surface_cloud(seat_lo, seat_hi)]))
    body, T = Body(), 60
    X = body.assemble(_static(FOOT, T, [0.7, 0.1, 0], rng, 0.002), _static(FOOT, T, [0.7, -0.1, 0], rng, 0.002),
                      _static(GLUTEUS, T, [1.25, 0, 0.455], rng, 0.002),
                      _static(BACK_UPRIGHT, T, [1.35, 0, 0.6], rng, 0.002), _static(OTHER, T, [1.3, 0, 1.1]))
    ann = annotate(X, scene, body.parts, CFG, FPS)
    acc, _ = _report("sitting on a 0.45 m box", ann, np.full(T, S.SITTING))
    assert acc == 1.0
    assert ann.part("left_foot").all() and ann.part("right_foot").all()  # feet down, still sitting


def test_sitting_down_transition():
    rng = np.random.default_rng(3)
    seat_lo, seat_hi = (1.0, -0.3, 0.0), (1.5, 0.3, 0.45)
    scene = point_cloud_distance(np.concatenate([floor_cloud(), box_surface_cloud(seat_lo, seat_hi)]))
    body, T = Body(), 120
    t = np.arange(T)
    t0, t1 = 30, 75  # the gluteus descends from 0.85 m to the seat over 1.5 s
    z = 0.85 + (0.455 - 0.85) * _ease((t - t0) / (t1 - t0))
    glute = GLUTEUS[None] + np.stack([np.full(T, 1.25), np.zeros(T), z], -1)[:, None]
    back = BACK_UPRIGHT[None] + np.stack([np.full(T, 1.35), np.zeros(T), z + 0.15], -1)[:, None]
    X = body.assemble(_static(FOOT, T, [0.7, 0.1, 0], rng, 0.001), _static(FOOT, T, [0.7, -0.1, 0], rng, 0.001),
                      glute, back, _static(OTHER, T, [1.3, 0, 1.1]))
    ann = annotate(X, scene, body.parts, CFG, FPS)
    gt = np.where(t < t1, S.IDLE, S.SITTING).astype(np.int8)
    acc, _ = _report("sit down", ann, gt)
    # the gluteus eases onto the seat: in its last ~0.25 s it is within 5 cm
    # and slower than 0.2 m/s, i.e. already anchored by the rule
    assert acc >= 0.9
    assert np.all(ann.states[:t0] == S.IDLE) and np.all(ann.states[t1:] == S.SITTING)
    first_sit = np.flatnonzero(ann.states == S.SITTING)[0]
    assert t1 - 8 <= first_sit <= t1


def test_lying_on_a_bed():
    rng = np.random.default_rng(4)
    bed_lo, bed_hi = (2.0, -0.5, 0.0), (4.0, 0.5, 0.55)
    scene = point_cloud_distance(np.concatenate([floor_cloud(), box_surface_cloud(bed_lo, bed_hi)]))
    body = Body()
    # Body() uses the upright back's vertex count; the flat slab has the same count
    assert len(BACK_FLAT) == len(BACK_UPRIGHT)
    T = 60
    X = body.assemble(_static(FOOT, T, [3.8, 0.1, 0.56], rng, 0.002), _static(FOOT, T, [3.8, -0.1, 0.56], rng, 0.002),
                      _static(GLUTEUS, T, [3.0, 0, 0.555], rng, 0.002), _static(BACK_FLAT, T, [2.6, 0, 0.555], rng, 0.002),
                      _static(OTHER, T, [2.2, 0, 0.56]))
    ann = annotate(X, scene, body.parts, CFG, FPS)
    acc, _ = _report("lying on a 0.55 m bed", ann, np.full(T, S.LYING))
    assert acc == 1.0
    assert ann.part("back").all() and ann.part("gluteus").all()


def test_floating_and_sliding_bodies_are_invalid():
    body, T = Body(), 45
    scene = point_cloud_distance(floor_cloud())
    up = [0, 0, 1.0]
    X = body.assemble(_static(FOOT, T, np.add([0, 0.1, 0], up)), _static(FOOT, T, np.add([0, -0.1, 0], up)),
                      _static(GLUTEUS, T, np.add([-0.1, 0, 0.85], up)), _static(BACK_UPRIGHT, T, np.add([-0.15, 0, 1.1], up)),
                      _static(OTHER, T, np.add([0, 0, 1.5], up)))
    ann = annotate(X, scene, body.parts, CFG, FPS)
    acc, _ = _report("floating 1 m above the floor", ann, np.full(T, S.INVALID))
    assert acc == 1.0 and not ann.valid.any()
    # feet on the floor but sliding at 1 m/s: in contact, not still -> not anchored
    slide = np.stack([np.arange(T) / FPS, np.zeros(T), np.zeros(T)], -1)[:, None]
    X2 = body.assemble(FOOT[None] + slide + [0, 0.1, 0], FOOT[None] + slide - [0, 0.1, 0],
                       _static(GLUTEUS, T, [-0.1, 0, 0.85]), _static(BACK_UPRIGHT, T, [-0.15, 0, 1.1]),
                       _static(OTHER, T, [0, 0, 1.5]))
    ann2 = annotate(X2, scene, body.parts, CFG, FPS)
    acc2, _ = _report("feet skating at 1 m/s", ann2, np.full(T, S.INVALID))
    assert acc2 == 1.0
    assert (ann2.contact_fraction[:, :2] > 0.3).all() and (ann2.speed[:, :2] > 0.9).all()


# --------------------------------------------------------------------------
# building blocks and inputs
# --------------------------------------------------------------------------
def test_precedence_rules():
    from demos_ros.core.states.annotation import classify_states

    rows = {  # lf, rf, glute, back -> state
        (1, 1, 0, 0): S.IDLE, (1, 0, 0, 0): S.LOCOMOTION, (0, 1, 0, 0): S.LOCOMOTION,
        (0, 0, 1, 0): S.SITTING, (1, 1, 1, 0): S.SITTING, (1, 0, 1, 0): S.SITTING,
        (0, 0, 0, 1): S.LYING, (0, 0, 1, 1): S.LYING, (1, 1, 1, 1): S.LYING, (0, 0, 0, 0): S.INVALID,
    }
    A = np.array(list(rows), bool)
    np.testing.assert_array_equal(classify_states(A), np.array(list(rows.values()), np.int8))
    # an upright trunk with its back anchored: leaning, not lying
    lean = np.array([(0, 0, 1, 1), (1, 1, 1, 1), (1, 1, 0, 1), (0, 0, 0, 1), (0, 0, 1, 1)], bool)
    upright = np.array([True, True, True, True, False])
    np.testing.assert_array_equal(classify_states(lean, upright),
                                  np.array([S.SITTING, S.SITTING, S.IDLE, S.INVALID, S.LYING], np.int8))


def test_temporal_cleaning():
    x = np.array([1, 1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0], bool)
    # the 1-frame gap is filled; the lone 1-frame anchor (index 10) is dropped
    np.testing.assert_array_equal(
        clean_anchor(x, gap_frames=2, min_frames=3),
        np.array([1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0], bool))
    L, I, V = S.LOCOMOTION, S.IDLE, S.INVALID
    s = np.array([L, L, I, I, L, L, V, L, I, I, I, I, I, I], np.int8)
    np.testing.assert_array_equal(
        fill_locomotion_gaps(s, 3), np.array([L, L, L, L, L, L, L, L, I, I, I, I, I, I], np.int8))


def test_missed_step_keeps_phase_monotone():
    """Two left strikes with no right strike between them: one full cycle, not half."""
    from demos_ros.core.states.annotation import locomotion_phase

    T = 80
    states = np.full(T, S.LOCOMOTION, np.int8)
    left = np.zeros(T, bool)
    right = np.zeros(T, bool)
    for a in (10, 46):           # left stances start at 10 and 46
        left[a:a + 20] = True
    right[28:40] = True          # a right stance at 28
    right[64:76] = True          # and at 64; a right strike should have been at ~28, 64
    left[28:30] = False
    phase, omega = locomotion_phase(states, left, right, FPS, 0.55)
    np.testing.assert_allclose(phase[[10, 28, 46, 64]], [0.0, 0.5, 0.0, 0.5], atol=1e-6)
    right2 = np.zeros(T, bool)   # now drop the right strikes entirely
    phase2, omega2 = locomotion_phase(states, left, right2, FPS, 0.55)
    np.testing.assert_allclose(omega2[11:46], 1 / 36.0, rtol=1e-6)   # 1 cycle in 36 frames
    assert np.all(omega2 > 0)


def test_point_cloud_and_grid_sdf_agree_on_a_floor_and_box():
    lo, hi = np.array([1.0, -0.3, 0.0]), np.array([1.5, 0.3, 0.45])

    def analytic(p):  # signed distance to floor (z=0, solid below) union box
        q = np.abs(p - (lo + hi) / 2) - (hi - lo) / 2
        box = np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)
        return np.minimum(p[:, 2], box)

    dim = 64
    bmin, bmax = np.array([-0.5, -1.0, -0.2]), np.array([2.5, 1.0, 1.5])
    axes = [np.linspace(bmin[i], bmax[i], dim) for i in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    sdf = analytic(nodes).reshape(dim, dim, dim)
    grid = grid_sdf_distance(sdf, bmin, bmax)
    rng = np.random.default_rng(5)
    q = rng.uniform(bmin, bmax, size=(2000, 3))
    cell = (bmax - bmin).max() / (dim - 1)
    np.testing.assert_allclose(grid(q), analytic(q), atol=cell)
    assert np.isinf(grid(np.array([[10.0, 0, 0]])))[0]
    # the annotation gives the same states with the SDF grid and with a scanned cloud
    body, T = Body(), 40
    X = body.assemble(_static(FOOT, T, [0.7, 0.1, 0]), _static(FOOT, T, [0.7, -0.1, 0]),
                      _static(GLUTEUS, T, [1.25, 0, 0.455]), _static(BACK_UPRIGHT, T, [1.35, 0, 0.6]),
                      _static(OTHER, T, [1.3, 0, 1.1]))
    cloud = point_cloud_distance(np.concatenate([floor_cloud(), box_surface_cloud(lo, hi)]))
    a1 = annotate(X, cloud, body.parts, CFG, FPS)
    a2 = annotate(X, grid, body.parts, CFG, FPS)
    np.testing.assert_array_equal(a1.states, a2.states)
    assert np.all(a1.states == S.SITTING)


def test_config_file_and_validation(tmp_path):
    cfg = AnnotationConfig.from_config()
    assert cfg == AnnotationConfig()  # the shipped yaml states the documented defaults
    f = tmp_path / "a.yaml"
    f.write_text("annotation:\n  contact_distance: 0.03\n")
    assert AnnotationConfig.from_config([f]).contact_distance == 0.03
    f.write_text("annotation:\n  contact_dist: 0.03\n")
    with pytest.raises(ConfigError, match="contact_dist"):
        AnnotationConfig.from_config([f])
    f.write_text("annotation:\n  speed_smoothing_frames: 4\n")
    with pytest.raises(ConfigError, match="odd"):
        AnnotationConfig.from_config([f])
    with pytest.raises(ValueError):
        dataclasses.replace(cfg, contact_fraction=0.0)


def test_bad_inputs_raise_clear_errors():
    body = Body()
    X = np.zeros((5, body.V, 3))
    scene = point_cloud_distance(floor_cloud())
    with pytest.raises(AnnotationError, match="back"):
        annotate(X, scene, {k: v for k, v in body.parts.items() if k != "back"})
    bad = dict(body.parts, gluteus=np.array([body.V + 3]))
    with pytest.raises(AnnotationError, match="outside"):
        annotate(X, scene, bad)
    with pytest.raises(AnnotationError, match=r"\(T, V, 3\)"):
        annotate(np.zeros((5, 3)), scene, body.parts)
    with pytest.raises(AnnotationError, match="returned shape"):
        annotate(X, lambda p: np.zeros(3), body.parts)
    one = annotate(X[:1], scene, body.parts)  # a single frame is allowed (speed 0)
    assert one.states.shape == (1,)


def test_one_sided_speed_removes_the_stance_start_delay():
    """With strikes on whole frames, min_one_sided detects them on the strike frame."""
    C = 30.0
    X, parts, scene, states_gt, phase_gt = walk_sequence(C=C, n_steps=9, stride=1.0)
    central = annotate(X, scene, parts, CFG, FPS)
    one_sided = annotate(X, scene, parts, dataclasses.replace(CFG, speed_estimate="min_one_sided"), FPS)
    _, err_c = _report("idle-walk-idle C=30, central", central, states_gt, phase_gt)
    acc, err_o = _report("idle-walk-idle C=30, min_one_sided", one_sided, states_gt, phase_gt)
    assert acc >= 0.95
    assert err_o.mean() < 0.01 < err_c.mean()


def test_point_cloud_distance_max_distance_and_errors():
    from demos_ros.core.states.scene_distance import SceneDistanceError

    floor = floor_cloud(step=0.05)
    full = point_cloud_distance(floor)
    capped = point_cloud_distance(floor, max_distance=0.05)
    q = np.random.default_rng(6).uniform([-1, -1, -0.2], [6, 1, 0.5], size=(300, 3))
    d, dc = full(q), capped(q)
    near = d < 0.05
    np.testing.assert_allclose(dc[near], d[near])
    assert np.all(np.isinf(dc[~near]))
    np.testing.assert_allclose(d, np.sqrt(np.min(((q[:, None] - floor[None]) ** 2).sum(-1), 1)), atol=1e-12)
    with pytest.raises(SceneDistanceError):
        point_cloud_distance(np.full((4, 3), np.nan))
    with pytest.raises(SceneDistanceError):
        point_cloud_distance(np.zeros((4, 2)))
