"""Anchor-state annotation on sequences built with the body model (stand-in or real SMPL-X).

Each sequence is posed with the body layer so that its states and phase are
known by construction: standing, a planted-foot walk with a known gait
phase, sitting on a box of the body's seat height, lying on a bed-height
box, and a body floating in the air.  Part vertex ids come from
``demos_ros.core.body.parts``.
"""
import dataclasses

import numpy as np
import pytest
import torch

from demos_ros.core import rotations
from demos_ros.core.states import AnchorState, AnnotationConfig, annotate, point_cloud_distance
from scene_clouds import box_surface_cloud, floor_cloud

model_mod = pytest.importorskip("demos_ros.core.body.model")
parts_mod = pytest.importorskip("demos_ros.core.body.parts")

torch.set_num_threads(1)
S = AnchorState
FPS = 30.0
CFG = AnnotationConfig.from_config()
# body_pose rows (joint index - 1)
L_HIP, R_HIP, L_KNEE, R_KNEE, L_ANKLE, R_ANKLE = 0, 1, 3, 4, 6, 7


@pytest.fixture(scope="module")
def body():
    return model_mod.BodyModel.from_config()


@pytest.fixture(scope="module")
def parts(body):
    return parts_mod.part_vertex_ids(body)


def _forward(body, pose, t=None, R=None):
    """pose (T, 21, 3) axis-angle -> world vertices (T, V, 3) float64."""
    T = pose.shape[0]
    t = np.zeros((T, 3)) if t is None else t
    R = np.broadcast_to(np.eye(3), (T, 3, 3)) if R is None else R
    with torch.no_grad():
        out = body.forward(model_mod.BodyParams(
            t=torch.as_tensor(t, dtype=torch.float32),
            r=torch.as_tensor(rotations.matrix_to_rot6d(np.ascontiguousarray(R)), dtype=torch.float32),
            body_pose=torch.as_tensor(pose, dtype=torch.float32)))
    return out.vertices.numpy().astype(np.float64)


def _jitter(X, T, scale=0.001, seed=0):
    """A static pose repeated over T frames with per-frame fitting jitter."""
    rng = np.random.default_rng(seed)
    return np.repeat(X, T, axis=0) + rng.normal(scale=scale, size=(T,) + X.shape[1:])


def _ease(u):
    return 0.5 - 0.5 * np.cos(np.pi * np.clip(u, 0.0, 1.0))


def _report(name, ann, gt, phase_gt=None):
    acc = float(np.mean(ann.states == gt))
    msg = f"[body model: {name}] state accuracy {acc:.3f} over {len(gt)} frames"
    err = None
    if phase_gt is not None:
        m = (gt == S.LOCOMOTION) & (ann.states == S.LOCOMOTION)
        d = np.abs(np.mod(ann.phase[m] - phase_gt[m], 1.0))
        err = np.minimum(d, 1 - d)
        msg += f"; phase error mean {err.mean():.4f} max {err.max():.4f} cycles"
    print(msg)
    return acc, err


def walk_sequence(body, parts, C=36.0, T=150, phi0=0.3, amp_deg=20.0, knee_deg=60.0):
    """Sagittal gait on the body model with planted stance feet.

    Gait phase phi = phi0 + t / C: the left foot is in stance for
    phi mod 1 in [0, 0.5), the right foot for [0.5, 1).  The stance hip
    extends linearly from +amp to -amp; the swing hip flexes from -amp to
    +amp with an ease-in/out profile while the knee flexes by
    knee * sin(pi u); each ankle keeps its foot level.  The root is moved
    so that the stance foot does not move and touches z = 0.
    """
    t = np.arange(T)
    phi = np.mod(phi0 + t / C, 1.0)
    left_stance = phi < 0.5
    u = np.where(left_stance, phi, phi - 0.5) / 0.5          # progress in the half cycle
    amp, kmax = np.deg2rad(amp_deg), np.deg2rad(knee_deg)
    stance_flex = amp * (1 - 2 * u)
    swing_flex = -amp + 2 * amp * _ease(u)
    swing_knee = kmax * np.sin(np.pi * u)
    flex = {"L": np.where(left_stance, stance_flex, swing_flex),
            "R": np.where(left_stance, swing_flex, stance_flex)}
    knee = {"L": np.where(left_stance, 0.0, swing_knee), "R": np.where(left_stance, swing_knee, 0.0)}
    pose = np.zeros((T, 21, 3))
    for side, hip, kn, an in (("L", L_HIP, L_KNEE, L_ANKLE), ("R", R_HIP, R_KNEE, R_ANKLE)):
        pose[:, hip, 0] = -flex[side]             # hip flexion is a negative rotation about SMPL-X x
        pose[:, kn, 0] = knee[side]               # knee flexion positive
        pose[:, an, 0] = flex[side] - knee[side]  # foot level: the three x-rotations cancel
    Lv = _forward(body, pose)                     # root at the origin, facing +x
    ids = {True: parts["left_foot"], False: parts["right_foot"]}
    root = np.zeros((T, 3))
    for k in range(T):
        stance = ids[bool(left_stance[k])]
        root[k, 2] = -Lv[k, stance, 2].min()
        if k == 0:
            continue
        if left_stance[k] != left_stance[k - 1]:  # new stance foot: plant it where it lands
            guess = root[k - 1, 0] + (root[k - 1, 0] - root[k - 2, 0] if k > 1 else 0.0)
            anchor = Lv[k, stance, 0].mean() + guess
        elif k == 1:
            anchor = Lv[0, stance, 0].mean()
        root[k, 0] = anchor - Lv[k, stance, 0].mean()
    X = Lv + root[:, None, :]
    phase_gt = phi  # 0 at left stance start, 0.5 at right stance start
    return X, phase_gt


def test_standing_is_idle(body, parts):
    h = body.rest_pelvis_height()
    X = _jitter(_forward(body, np.zeros((1, 21, 3)), t=np.array([[0, 0, h]])), 40)
    ann = annotate(X, point_cloud_distance(floor_cloud(x=(-1.5, 6.5), y=(-1.2, 1.2))), parts, CFG, FPS)
    acc, _ = _report("standing still", ann, np.full(40, S.IDLE))
    assert acc == 1.0


def test_floating_is_invalid(body, parts):
    h = body.rest_pelvis_height()
    X = _jitter(_forward(body, np.zeros((1, 21, 3)), t=np.array([[0, 0, h + 0.5]])), 40)
    ann = annotate(X, point_cloud_distance(floor_cloud(x=(-1.5, 6.5), y=(-1.2, 1.2))), parts, CFG, FPS)
    acc, _ = _report("floating 0.5 m up", ann, np.full(40, S.INVALID))
    assert acc == 1.0


@pytest.mark.parametrize("estimate,max_mean_err", [("central", 0.06), ("min_one_sided", 0.03)])
def test_walking_states_and_phase(body, parts, estimate, max_mean_err):
    C = 36.0
    X, phase_gt = walk_sequence(body, parts, C=C)
    # the construction plants the stance foot: < 1 mm drift per frame
    lf = X[:, parts["left_foot"]]
    stance = phase_gt < 0.5
    drift = np.linalg.norm(np.diff(lf, axis=0), axis=-1).mean(-1)[stance[1:] & stance[:-1]]
    assert drift.max() < 1e-3
    cfg = dataclasses.replace(CFG, speed_estimate=estimate)
    ann = annotate(X, point_cloud_distance(floor_cloud(x=(-1.5, 6.5), y=(-1.2, 1.2))), parts, cfg, FPS)
    gt = np.full(len(X), S.LOCOMOTION, np.int8)
    acc, err = _report(f"walk C={C:.0f} frames, {estimate} speed", ann, gt, phase_gt)
    assert acc >= 0.95
    # the true strikes fall between frames (up to 1 frame of sampling lag);
    # central differences add about one more frame for a foot landing with speed
    assert err.mean() < max_mean_err and err.max() < 0.1
    loco = ann.states == S.LOCOMOTION
    np.testing.assert_allclose(np.median(ann.omega[loco]), 1.0 / C, rtol=0.05)


def test_sitting_on_a_box_of_seat_height(body, parts):
    pose = np.zeros((1, 21, 3))
    pose[0, [L_HIP, R_HIP], 0] = -np.pi / 2    # thighs horizontal
    pose[0, [L_KNEE, R_KNEE], 0] = np.pi / 2   # shanks vertical, feet level
    Lv = _forward(body, pose)[0]
    feet = np.concatenate([parts["left_foot"], parts["right_foot"]])
    Lv[:, 2] -= Lv[feet, 2].min()              # feet on the floor
    glute = Lv[parts["gluteus"]]
    seat_h = glute[:, 2].min() - 0.003
    knee_x = Lv[feet, 0].min()
    lo = (glute[:, 0].min() - 0.05, -0.3, 0.0)
    hi = (knee_x - 0.05, 0.3, seat_h)
    print(f"[body model] seat height {seat_h:.3f} m")
    assert 0.3 < seat_h < 0.65
    scene = point_cloud_distance(np.concatenate([floor_cloud(x=(-1.5, 6.5), y=(-1.2, 1.2)), box_surface_cloud(lo, hi)]))
    ann = annotate(_jitter(Lv[None], 40), scene, parts, CFG, FPS)
    acc, _ = _report("sitting on a box", ann, np.full(40, S.SITTING))
    assert acc == 1.0
    assert ann.part("left_foot").all() and not ann.part("back").any()


def test_lying_on_a_bed_height_box(body, parts):
    # supine: body forward (x) -> world up, body up (z) -> world -x, body left stays +y
    R = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    assert np.isclose(np.linalg.det(R), 1.0)
    bed_h = 0.55
    Lv = _forward(body, np.zeros((1, 21, 3)), R=R[None])[0]
    Lv[:, 2] += bed_h + 0.003 - Lv[:, 2].min()
    lo = (Lv[:, 0].min() - 0.1, -0.5, 0.0)
    hi = (Lv[:, 0].max() + 0.1, 0.5, bed_h)
    scene = point_cloud_distance(np.concatenate([floor_cloud(x=(-3, 3), y=(-1.2, 1.2)), box_surface_cloud(lo, hi)]))
    ann = annotate(_jitter(Lv[None], 40), scene, parts, CFG, FPS)
    acc, _ = _report("lying on a 0.55 m bed", ann, np.full(40, S.LYING))
    assert acc == 1.0
    assert ann.part("back").all()


def test_leaning_on_a_backrest_is_sitting_not_lying(body, parts):
    pose = np.zeros((1, 21, 3))
    pose[0, [L_HIP, R_HIP], 0] = -np.pi / 2
    pose[0, [L_KNEE, R_KNEE], 0] = np.pi / 2
    Lv = _forward(body, pose)[0]
    feet = np.concatenate([parts["left_foot"], parts["right_foot"]])
    Lv[:, 2] -= Lv[feet, 2].min()
    glute, back = Lv[parts["gluteus"]], Lv[parts["back"]]
    seat_h = glute[:, 2].min() - 0.003
    seat = box_surface_cloud((glute[:, 0].min() - 0.05, -0.3, 0.0), (Lv[feet, 0].min() - 0.05, 0.3, seat_h))
    rear = back[:, 0].min() - 0.003                     # a backrest touching the back
    rest = box_surface_cloud((rear - 0.1, -0.3, seat_h), (rear, 0.3, seat_h + 0.6))
    scene = point_cloud_distance(np.concatenate([floor_cloud(x=(-1.5, 6.5), y=(-1.2, 1.2)), seat, rest]))
    X = _jitter(Lv[None], 30)
    ann = annotate(X, scene, parts, CFG, FPS)
    assert ann.part("back").all() and ann.part("gluteus").all()   # both touch and are still
    acc, _ = _report("leaning on a backrest", ann, np.full(30, S.SITTING))
    assert acc == 1.0
    literal = annotate(X, scene, parts, dataclasses.replace(CFG, lying_max_back_rise=None), FPS)
    assert np.all(literal.states == S.LYING)                        # the paper's literal rule
