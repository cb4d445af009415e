"""Procedural motion: quality bounds, annotator agreement, determinism, gait figures, sitting."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from demos_ros.core.config import ConfigError
from demos_ros.core.constants import FPS
from demos_ros.core.body.sequence import forward_frames, forward_record
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.generator import MotionGenerator, SceneContext
from demos_ros.core.procedural.ik import leg_ik
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.quality import measure
from demos_ros.core.procedural.skeleton import Skeleton, rot_z
from demos_ros.core.procedural.stand import idle_track, stand_at
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.walk import walk_track
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.world.layout import generate_scene

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def gen():
    return MotionGenerator.from_config()


@pytest.fixture(scope="module")
def ctx():
    return SceneContext.build(generate_scene(0, "room"))


@pytest.fixture(scope="module")
def motions(gen, ctx):
    out = {}
    for program, seed in (("walk", 1), ("sit", 1), ("lie", 1)):
        rec = gen.generate(ctx, seed, program)
        fw = forward_record(gen.model, rec)
        out[program] = (rec, fw, measure(rec, fw["joints"], fw["vertices"], ctx.distance, gen.parts))
    return out


@pytest.mark.parametrize("program", ["walk", "sit", "lie"])
def test_motion_quality_bounds(motions, program):
    rec, _, q = motions[program]
    print(program, q)
    assert q.skating_p95 < 0.01, f"stance foot skating p95 {q.skating_p95:.4f} m/frame"
    assert q.penetration_p99 < 0.02, f"penetration p99 {q.penetration_p99:.4f} m"
    assert q.max_joint_step < 0.15, f"frame-to-frame joint jump {q.max_joint_step:.3f} m"
    assert q.agreement >= 0.95, f"annotator agreement {q.agreement:.3f}"
    assert (rec.state != AnchorState.INVALID).all()


def test_phase_labels(motions):
    rec = motions["walk"][0]
    loco = rec.state == AnchorState.LOCOMOTION
    assert loco.any() and (rec.state == AnchorState.IDLE).any()
    assert np.all(rec.phase[~loco] == 0.0)
    assert np.all((rec.phase >= 0.0) & (rec.phase < 1.0))
    # phase 0 at left heel strikes: the left foot lands (contact rises) where the phase wraps
    rise = np.flatnonzero(rec.labels.contact[1:, 0] & ~rec.labels.contact[:-1, 0]) + 1
    rise = rise[loco[rise]]
    assert len(rise) >= 2
    near = np.minimum(rec.phase[rise], 1.0 - rec.phase[rise])
    assert near.max() < 0.06


def test_sitting_ends_on_the_seat(gen, ctx, motions):
    rec, fw, _ = motions["sit"]
    name, a, k = next(s for s in rec.labels.segments if s[0] == "sit_idle")
    assert np.all(rec.state[a:a + k] == AnchorState.SITTING)
    glute = fw["vertices"][a:a + k][:, gen.parts["gluteus"]]
    seat_h = min((s.height for s in ctx.semantics.seats),
                 key=lambda h: abs(h - glute[..., 2].min()))
    assert abs(glute[..., 2].min() - seat_h) < 0.02
    d = ctx.distance(glute.reshape(-1, 3).astype(np.float64))
    assert (d < 0.05).mean() > 0.1          # the gluteus touches the seat
    # the feet stay planted while sitting down
    down = next(s for s in rec.labels.segments if s[0] == "sit_down")
    ank = fw["joints"][down[1]:down[1] + down[2], 7:9]
    assert np.ptp(ank, axis=0).max() < 0.005


def test_lying_rests_the_back_on_the_bed(gen, ctx, motions):
    rec, fw, _ = motions["lie"]
    names = [s[0] for s in rec.labels.segments]
    assert names.index("sit_down") < names.index("lie_down") < names.index("lie_idle") < names.index("get_up")
    name, a, k = next(s for s in rec.labels.segments if s[0] == "lie_idle")
    assert np.all(rec.state[a:a + k] == AnchorState.LYING)
    bed = ctx.semantics.beds[0]
    back = fw["vertices"][a:a + k][:, gen.parts["back"]]
    d = ctx.distance(back.reshape(-1, 3).astype(np.float64))
    assert (d < 0.05).mean() > 0.1                       # the back touches the mattress
    assert abs(back[..., 2].min() - bed.height) < 0.02
    # supine: the chest faces up, the head points along the bed
    R = rec.root_matrix()[a]
    assert R[2, 0] > 0.95
    # lying down takes 3-5 s and ends where lying starts, continuously
    down = next(s for s in rec.labels.segments if s[0] == "lie_down")
    assert 3.0 <= down[2] / rec.fps <= 5.0
    assert np.linalg.norm(fw["joints"][a] - fw["joints"][a - 1], axis=-1).max() < 0.02


def test_generator_record_fields(motions):
    """The generator's record carries the stored fields (ω, kind, goals) and its procedural labels."""
    for program, (rec, _, _) in motions.items():
        T = len(rec)
        assert rec.kind == program and rec.fps == 30.0 and rec.labels is not None
        assert rec.labels.contact.shape == (T, 4) and rec.labels.knee.shape == (T, 2)
        assert sum(k for _, _, k in rec.labels.segments) == T
        loco = rec.state == AnchorState.LOCOMOTION
        assert np.all(rec.omega[loco] > 0) and np.all(rec.omega[~loco] == 0)
        goals = rec.goals()
        last = goals == T - 1
        assert np.all(goals[~last] > np.arange(T)[~last])          # a goal lies ahead ...
        assert np.all(rec.state[goals[~last]] != AnchorState.LOCOMOTION)   # ... at a rest


def test_generation_is_deterministic(gen, ctx):
    a = gen.generate(ctx, 7, "walk", fix_penetration=False)
    b = gen.generate(ctx, 7, "walk", fix_penetration=False)
    c = gen.generate(ctx, 8, "walk", fix_penetration=False)
    for f in ("t", "r6", "body_pose", "hand_pca", "state", "phase", "omega", "goal_frame", "betas"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert len(a) != len(c) or not np.array_equal(a.t, c.t)


def test_gait_figures_match_normative_ranges(gen):
    cfg = MotionConfig()
    sk = Skeleton.from_model(gen.model, np.zeros(10), gen.parts)
    st = stand_at(sk, (0.0, 0.0), 0.0, 0.0)
    path = np.stack([np.linspace(0, 12, 121), np.zeros(121)], -1)
    tr, _ = walk_track(sk, cfg, st, path, np.zeros(121), 1.3)
    local, knee = solve_track(tr, sk)
    strikes = np.flatnonzero(tr.contact[1:, 0] & ~tr.contact[:-1, 0]) + 1       # left heel strikes
    mid = strikes[2:-2]                                                         # steady part
    stride_time = np.diff(mid) / FPS
    cadence = 2 * 60.0 / stride_time.mean()
    stride = np.linalg.norm(np.diff(tr.ankle[mid, 0, :2], axis=0), axis=1).mean()
    peak = np.rad2deg(knee[strikes[1]:strikes[-2], 0].max())
    print(f"cadence {cadence:.1f} steps/min, stride {stride:.2f} m, knee peak {peak:.1f} deg")
    assert 100 <= cadence <= 120
    assert 1.2 <= stride <= 1.5
    assert 55 <= peak <= 70
    # pelvis bob (normative 4-5 cm per step), highest in mid-stance
    z = tr.t[mid[0]:mid[-1], 2]
    print(f"pelvis vertical excursion {np.ptp(z):.3f} m")
    assert 0.03 <= np.ptp(z) <= 0.06
    # stance knee: loading-response flexion of 10-30 deg after heel strike, nearly
    # straight (< 8 deg) in mid-stance
    for a, b in zip(mid[:-1], mid[1:]):
        k = np.rad2deg(knee[a:b, 0][tr.contact[a:b, 0]])              # one left stance
        n = len(k)
        print(f"stance knee: loading peak {k[:n // 3].max():.1f}, mid-stance min {k[n // 4: 3 * n // 4].min():.1f} deg")
        assert 10 <= k[:n // 3].max() <= 30
        assert k[n // 4: 3 * n // 4].min() < 8


def test_step_length_scales_with_leg_length(gen):
    """Shorter legs take shorter, quicker steps at the same walking speed."""
    cfg = MotionConfig()
    path = np.stack([np.linspace(0, 12, 121), np.zeros(121)], -1)
    out = {}
    for b in (-2.0, 2.0):
        sk = Skeleton.from_model(gen.model, np.full(10, b), gen.parts)
        tr, _ = walk_track(sk, cfg, stand_at(sk, (0.0, 0.0), 0.0, 0.0), path, np.zeros(121), 1.3)
        strikes = (np.flatnonzero(tr.contact[1:, 0] & ~tr.contact[:-1, 0]) + 1)[2:-2]
        stride = np.linalg.norm(np.diff(tr.ankle[strikes, 0, :2], axis=0), axis=1).mean()
        speed = stride / (np.diff(strikes).mean() / FPS)
        out[b] = (stride / sk.leg_length, 2 * 60.0 / (np.diff(strikes).mean() / FPS), speed)
        print(f"beta {b:+.0f}: leg {sk.leg_length:.3f} m, stride/leg {out[b][0]:.2f}, "
              f"cadence {out[b][1]:.0f} steps/min, speed {speed:.2f} m/s")
    assert out[-2.0][1] > out[2.0][1] + 10                          # quicker steps
    assert abs(out[-2.0][0] - out[2.0][0]) < 0.25 * out[2.0][0]     # similar relative stride
    assert abs(out[-2.0][2] - out[2.0][2]) < 0.1                    # at the same speed


def test_leg_ik_reaches_targets():
    rng = np.random.default_rng(0)
    hip, knee, ankle = np.array([0.0, 0.09, -0.08]), np.array([0.01, 0.1, -0.45]), np.array([-0.02, 0.105, -0.87])
    T = 50
    tgt = hip + np.stack([rng.uniform(-0.2, 0.2, T), rng.uniform(0.0, 0.2, T), rng.uniform(-0.7, -0.45, T)], -1)
    pole = np.tile([1.0, 0.0, 0.0], (T, 1))
    foot = rot_z(rng.uniform(-0.5, 0.5, T))
    Rh, Rk, Ra, k = leg_ik(hip, knee, ankle, tgt, pole, foot)
    reached = hip + np.einsum("tij,j->ti", Rh, knee - hip) + np.einsum("tij,j->ti", Rh @ Rk, ankle - knee)
    np.testing.assert_allclose(reached, tgt, atol=1e-9)
    np.testing.assert_allclose(Rh @ Rk @ Ra, foot, atol=1e-9)
    assert (k > 0).all()


def test_idle_keeps_feet_planted(gen):
    cfg = MotionConfig()
    sk = Skeleton.from_model(gen.model, np.zeros(10), gen.parts)
    st = stand_at(sk, (1.0, 2.0), 0.5, 0.0)
    tr = idle_track(sk, cfg, st, 2.0, np.random.default_rng(0))
    local, _ = solve_track(tr, sk)
    T = len(tr)
    fw = forward_frames(gen.model, tr.t, tr.R, sk.betas, to_smplx_body_pose(local), np.zeros((T, 2, 12)))
    feet = fw["vertices"][:, np.concatenate([gen.parts["left_foot"], gen.parts["right_foot"]])]
    assert np.ptp(feet, axis=0).max() < 1e-3
    assert abs(feet[..., 2].min()) < 0.005
    assert np.ptp(tr.t[:, :2], axis=0).max() > 0.003                # but the body sways


def test_config_rejects_bad_values():
    with pytest.raises(ValueError):
        MotionConfig(speed_range=(1.6, 0.5))
    with pytest.raises(ValueError):
        MotionConfig(max_joint_step=0.0)
    with pytest.raises(ConfigError, match="fps"):                       # one frame rate: constants.FPS
        MotionConfig.from_config(fps=25.0)


def test_track_concat_keeps_fields():
    cfg = MotionConfig()
    from demos_ros.core.body.model import BodyModel
    from demos_ros.core.body.parts import part_vertex_ids
    m = BodyModel.from_config()
    sk = Skeleton.from_model(m, np.zeros(10), part_vertex_ids(m))
    st = stand_at(sk, (0.0, 0.0), 0.0, 0.0)
    a = idle_track(sk, cfg, st, 0.5, np.random.default_rng(0))
    b = Track.concat([a, a])
    assert len(b) == 2 * len(a) and b.local.shape == (2 * len(a), 22, 3, 3)


def _walk_joints(gen, cfg, sk, path, speed):
    st = stand_at(sk, tuple(path[0]), float(np.arctan2(*(path[1] - path[0])[::-1])), 0.0)
    tr, _ = walk_track(sk, cfg, st, path, np.zeros(len(path)), speed)
    local, _ = solve_track(tr, sk)
    T = len(tr)
    return tr, forward_frames(gen.model, tr.t, tr.R, sk.betas, to_smplx_body_pose(local), np.zeros((T, 2, 12)),
                              vertices=False)["joints"]


@pytest.mark.parametrize("shape", ["straight", "turn"])
def test_fastest_walk_keeps_joint_steps_under_bound(gen, shape):
    """The top of speed_range (1.6 m/s) is walked, and no joint moves 0.15 m in a frame."""
    cfg = MotionConfig.from_config()
    assert cfg.speed_range[1] >= 1.6
    sk = Skeleton.from_model(gen.model, np.full(10, 1.5), gen.parts)        # a tall body
    if shape == "straight":
        path = np.stack([np.linspace(0, 10, 101), np.zeros(101)], -1)
    else:                                       # 90 deg corner with a 0.4 m radius
        a = np.linspace(0, np.pi / 2, 20)
        arc = np.stack([4.0 + 0.4 * np.sin(a), 0.4 - 0.4 * np.cos(a)], -1)
        path = np.vstack([np.stack([np.linspace(0, 4, 41), np.zeros(41)], -1)[:-1], arc,
                          np.stack([np.full(30, 4.4), np.linspace(0.4, 4.4, 31)[1:]], -1)])
    tr, joints = _walk_joints(gen, cfg, sk, path, cfg.speed_range[1])
    step = np.linalg.norm(np.diff(joints, axis=0), axis=-1)                 # (T-1, 55)
    print(shape, f"max joint step {step.max():.4f} m at joint {int(step.max(0).argmax())}")
    assert step.max() < 0.15
    if shape == "straight":
        # the steady part really is walked at the requested speed
        loco = np.flatnonzero(tr.states == AnchorState.LOCOMOTION)
        mid = loco[len(loco) // 3: 2 * len(loco) // 3]
        v = np.linalg.norm(tr.t[mid[-1], :2] - tr.t[mid[0], :2]) / ((mid[-1] - mid[0]) / FPS)
        print(f"steady speed {v:.3f} m/s")
        assert v > 0.97 * cfg.speed_range[1]


@pytest.mark.parametrize("edge", [3.0, 3.1, 3.2, 3.3])
def test_planted_feet_never_straddle_a_kerb(gen, edge):
    """Walking up a 15 cm kerb, every planted foot rests wholly on one level (no floating heel or toes)."""
    cfg = MotionConfig()
    sk = Skeleton.from_model(gen.model, np.zeros(10), gen.parts)

    def floor(xy):
        return np.where(np.asarray(xy)[:, 0] > edge, 0.15, 0.0)

    path = np.stack([np.linspace(0, 6, 61), np.zeros(61)], -1)
    tr, _ = walk_track(sk, cfg, stand_at(sk, (0.0, 0.0), 0.0, 0.0), path, floor(path), 1.3, floor_fn=floor)
    for f in (0, 1):
        planted = tr.contact[:, f]
        heel = tr.ankle[planted, f] + np.einsum("tij,j->ti", tr.foot_R[planted, f], sk.heel)
        tip = tr.ankle[planted, f] + np.einsum("tij,j->ti", tr.foot_R[planted, f], sk.toe_tip)
        ball = tr.ankle[planted, f] + np.einsum("tij,j->ti", tr.foot_R[planted, f], sk.toe)
        z_floor = np.maximum(floor(heel[:, :2]), floor(tip[:, :2]))
        assert np.all(floor(heel[:, :2]) == floor(tip[:, :2])), "a planted foot straddles the kerb edge"
        sole = np.minimum(heel[:, 2], ball[:, 2])             # the heel or the ball is on the floor
        assert np.abs(sole - z_floor).max() < 0.01, "a planted foot floats above or sinks into the floor"


def test_swinging_feet_stay_beside_the_path_in_a_sharp_corner(gen):
    """In a sharp corner a swinging foot follows the path round it, not a chord across the corner
    (the planner keeps the path, not chords between footprints, clear of furniture)."""
    cfg = MotionConfig()
    sk = Skeleton.from_model(gen.model, np.zeros(10), gen.parts)
    path = np.vstack([np.stack([np.linspace(0, 3, 31), np.zeros(31)], -1),
                      np.stack([np.full(30, 3.0), np.linspace(0.1, 3.0, 30)], -1)])    # 90 deg corner
    tr, joints = _walk_joints(gen, cfg, sk, path, 1.6)
    dense = np.vstack([np.stack([np.linspace(0, 3, 301), np.zeros(301)], -1),
                       np.stack([np.full(300, 3.0), np.linspace(0.01, 3.0, 300)], -1)])
    for f, j in ((0, 10), (1, 11)):                                    # foot joints
        swing = ~tr.contact[:, f]
        d = np.linalg.norm(joints[swing, j, None, :2] - dense[None], axis=-1).min(1)
        print(f"foot {f}: farthest from the path in swing {d.max():.3f} m")
        assert d.max() < 0.2          # footprints lie 0.08 m beside the path, the foot joint ~0.1 m more
