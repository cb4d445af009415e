"""The evaluation metrics on hand-built cases with known answers, their invariances and their errors."""
import numpy as np
import pytest
import scipy.linalg

from demos_ros.core import rotations
from demos_ros.core.constants import BODY_LATENT_DIM, HORIZON, NUM_JOINTS, ROT6D_DIM
from demos_ros.core.eval import diversity, frechet, physical, reconstruction
from demos_ros.core.eval.checks import EvalInputError

RNG = np.random.default_rng(0)
B, K = 3, HORIZON


def identity_r6(*lead):
    return np.broadcast_to(np.array([1.0, 0, 0, 0, 1, 0]), (*lead, ROT6D_DIM)).copy()


# ---------------------------------------------------------------- reconstruction
def test_transl_orient_pose_l1_are_mean_absolute_errors_per_component():
    t = RNG.normal(size=(B, K, 3))
    off = np.array([0.03, -0.06, 0.0])                                 # |off| mean per axis 0.03 m
    assert np.allclose(reconstruction.transl_l1(t + off, t), 0.03)
    r6 = identity_r6(B, K)
    assert np.allclose(reconstruction.orient_l1(r6 + 0.12, r6), 0.12)
    z = RNG.normal(size=(B, K, BODY_LATENT_DIM))
    z2 = z.copy()
    z2[1, :, 0] += 3.2                                                  # one component of one sample
    assert np.allclose(reconstruction.pose_l1(z2, z), [0, 3.2 / BODY_LATENT_DIM, 0])


def test_mpjpe_is_global_by_default_and_root_relative_ignores_a_translation():
    j = RNG.normal(size=(B, K, NUM_JOINTS, 3))
    shifted = j + np.array([0.0, 0.3, 0.4])                             # 0.5 m away
    assert np.allclose(reconstruction.mpjpe(shifted, j), 500.0)        # mm, global
    assert np.allclose(reconstruction.mpjpe(shifted, j, root_relative=True), 0.0, atol=1e-9)
    # a per-frame translation too (a route error) leaves the root-relative error unchanged
    per_frame = j + RNG.normal(size=(B, K, 1, 3))
    bent = per_frame.copy()
    bent[:, :, 5] += [0.01, 0, 0]                                       # one joint 1 cm off
    assert np.allclose(reconstruction.mpjpe(bent, j, root_relative=True), 10.0 / NUM_JOINTS)


def test_mpvpe_root_relative_needs_the_pelvis_and_ignores_translation():
    v = RNG.normal(size=(2, 4, 100, 3))
    pelvis = RNG.normal(size=(2, 4, 3))
    d = np.array([1.0, 2.0, 2.0])                                       # 3 m
    assert np.allclose(reconstruction.mpvpe(v + d, v), 3000.0)
    assert np.allclose(reconstruction.mpvpe(v + d, v, True, pelvis + d, pelvis), 0.0, atol=1e-9)
    with pytest.raises(EvalInputError, match="pred_pelvis and gt_pelvis"):
        reconstruction.mpvpe(v, v, root_relative=True)


@pytest.mark.parametrize("call, match", [
    (lambda: reconstruction.transl_l1(np.zeros((2, 5, 3)), np.zeros((2, 6, 3))), "differ in shape"),
    (lambda: reconstruction.transl_l1(np.zeros((2, 5, 2)), np.zeros((2, 5, 2))), r"trailing axes \(3\)"),
    (lambda: reconstruction.orient_l1(np.zeros((2, 5, 3)), np.zeros((2, 5, 3))), r"trailing axes \(6\)"),
    (lambda: reconstruction.mpjpe(np.zeros((5, 55, 3)), np.zeros((5, 55, 3))), "expected 4 axes"),
    (lambda: reconstruction.pose_l1(np.full((1, 2, 32), np.nan), np.zeros((1, 2, 32))), "NaN"),
])
def test_mismatched_or_bad_inputs_raise_errors_naming_the_metric(call, match):
    with pytest.raises(EvalInputError, match=match):
        call()


def test_every_metric_returns_one_value_per_sample():
    j = RNG.normal(size=(B, K, NUM_JOINTS, 3))
    assert reconstruction.mpjpe(j, j).shape == (B,)
    assert physical.joint_step(j).shape == (B,)
    assert physical.non_collision(np.ones((B, K, 7))).shape == (B,)


# ---------------------------------------------------------------- contact / non-collision
class Floor:
    """Signed distance to the floor z = 0 (negative below) plus an optional box (negative inside)."""

    def __init__(self, box=None):
        self.box = box

    def __call__(self, p):
        d = p[:, 2].copy()
        if self.box is not None:
            lo, hi = map(np.asarray, self.box)
            c, h = (lo + hi) / 2, (hi - lo) / 2
            q = np.abs(p - c) - h
            box = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
            d = np.minimum(d, box)
        return d


def body_points(lowest_z, n=500):
    """A stand-up cylinder of points 1.7 m tall whose lowest point is at ``lowest_z``."""
    a = RNG.uniform(0, 2 * np.pi, n)
    z = np.linspace(0, 1.7, n) + lowest_z
    return np.stack([0.15 * np.cos(a), 0.15 * np.sin(a), z], 1)


def test_a_body_floating_5cm_is_collision_free_and_in_contact_only_within_tolerance():
    pts = body_points(0.05)[None, None]                                 # (1, 1, V, 3)
    sdf = physical.scene_sdf_at(Floor(), pts)                           # (1, 1, V)
    assert physical.non_collision(sdf)[0] == 1.0
    assert physical.contact(sdf, tolerance=0.02)[0] == 0.0              # 5 cm gap > 2 cm tolerance
    assert physical.contact(sdf, tolerance=0.06)[0] == 1.0
    assert physical.contact(sdf, tolerance=0.0)[0] == 0.0               # PSI's literal rule


def test_a_body_sunk_into_a_box_collides():
    box = ((-0.5, -0.5, 0.0), (0.5, 0.5, 0.45))                         # a 45 cm high box under the body
    pts = body_points(0.2)[None, None]
    sdf = physical.scene_sdf_at(Floor(box), pts)
    inside = (pts[0, 0, :, 2] < 0.45).mean()                            # share of points inside the box
    assert physical.non_collision(sdf)[0] == pytest.approx(1 - inside, abs=1e-9)
    assert physical.non_collision(sdf)[0] < 1.0
    assert physical.contact(sdf, 0.02)[0] == 1.0


def test_contact_and_non_collision_average_over_bodies():
    up, sunk = body_points(0.05), body_points(-0.1)
    sdf = physical.scene_sdf_at(Floor(), np.stack([up, sunk])[None])    # (1, 2 bodies, V)
    frac_free = (sunk[:, 2] > 0).mean()
    assert physical.non_collision(sdf)[0] == pytest.approx((1 + frac_free) / 2)
    assert physical.contact(sdf, 0.02)[0] == 0.5


# ---------------------------------------------------------------- foot skating / joint step
def feet_track(K=30, slide=0.01, height=0.02):
    """(1, K, 2, 3) two feet: the left slides `slide` m/frame along x at `height`, the right swings high."""
    f = np.zeros((1, K, 2, 3))
    f[0, :, 0, 0] = slide * np.arange(K)
    f[0, :, 0, 2] = height
    f[0, :, 1, 1] = -0.2
    f[0, :, 1, 0] = 0.05 * np.arange(K)                                 # fast, but in the air
    f[0, :, 1, 2] = 0.3
    return f


def test_a_foot_sliding_1cm_per_frame_in_contact_skates_1cm_per_frame():
    f = feet_track()
    s = physical.foot_skating(f, f[..., 2], contact_height=0.05)
    assert len(s) == 29                                                 # only the planted foot, every pair
    assert np.allclose(s, 0.01)
    assert physical.skating_percentiles(s) == pytest.approx((0.01, 0.01))
    # lifted above the contact height it does not count
    assert len(physical.foot_skating(feet_track(height=0.08), feet_track(height=0.08)[..., 2], 0.05)) == 0
    assert all(np.isnan(physical.skating_percentiles([])))


def test_foot_skating_counts_only_pairs_of_frames_both_in_contact():
    f = feet_track(K=5)
    h = f[..., 2].copy()
    h[0, 2, 0] = 0.2                                                    # foot lifted in frame 2
    s = physical.foot_skating(f, h, 0.05)
    assert len(s) == 2                                                  # pairs (0,1) and (3,4)
    with pytest.raises(EvalInputError, match="does not match feet"):
        physical.foot_skating(f, h[:, :4], 0.05)


def test_joint_step_is_the_largest_joint_displacement_per_frame():
    j = np.zeros((2, 10, NUM_JOINTS, 3))
    j[0, 5:, 7] += [0.0, 0.0, 0.12]                                     # joint 7 jumps 12 cm at frame 5
    j[1] = np.arange(10)[:, None, None] * np.array([0.03, 0.04, 0.0])   # everything moves 5 cm/frame
    assert np.allclose(physical.joint_step(j), [0.12, 0.05])
    assert physical.joint_step(j[:, :1]).tolist() == [0.0, 0.0]


# ---------------------------------------------------------------- Fréchet distance
def test_frechet_distance_of_known_gaussians():
    D = 5
    A = RNG.normal(size=(D, D))
    S = A @ A.T + 0.1 * np.eye(D)
    mu = RNG.normal(size=D)
    assert frechet.frechet_distance(mu, S, mu, S) == pytest.approx(0.0, abs=1e-9)
    d = np.array([1.0, -2.0, 0.5, 0.0, 3.0])
    assert frechet.frechet_distance(mu, S, mu + d, S) == pytest.approx(float(d @ d), rel=1e-9)
    # 1-D: (σ1 - σ2)²
    assert frechet.frechet_distance([0.0], [[4.0]], [0.0], [[1.0]]) == pytest.approx(1.0)


def test_frechet_trace_term_matches_scipy_sqrtm():
    D = 6
    A, C = RNG.normal(size=(D, D)), RNG.normal(size=(D, D))
    S1, S2 = A @ A.T + 0.05 * np.eye(D), C @ C.T + 0.05 * np.eye(D)
    m1, m2 = RNG.normal(size=D), RNG.normal(size=D)
    covmean = scipy.linalg.sqrtm(S1 @ S2).real
    ref = float(np.sum((m1 - m2) ** 2) + np.trace(S1) + np.trace(S2) - 2 * np.trace(covmean))
    assert frechet.frechet_distance(m1, S1, m2, S2) == pytest.approx(ref, rel=1e-8)
    assert np.allclose(frechet.sqrtm_psd(S1) @ frechet.sqrtm_psd(S1), S1)


def test_identical_feature_sets_give_zero_and_shifted_sets_the_squared_shift():
    X = RNG.normal(size=(400, 8)) * RNG.uniform(0.1, 10, size=8)        # features of mixed scales
    assert frechet.frechet_distance_sets(X, X) == pytest.approx(0.0, abs=1e-8)
    sd = X.std(axis=0)
    shift = 0.5 * sd                                                    # half a std on every feature
    assert frechet.frechet_distance_sets(X, X + shift) == pytest.approx(8 * 0.25, rel=1e-9)
    with pytest.raises(EvalInputError, match="features"):
        frechet.frechet_distance_sets(X, X[:, :7])


def test_motion_features_do_not_depend_on_where_and_which_way_a_motion_starts():
    Bm, P = 4, BODY_LATENT_DIM
    t = np.cumsum(RNG.normal(scale=0.03, size=(Bm, K, 3)), axis=1)
    yaw = RNG.uniform(-np.pi, np.pi, size=(Bm, K))
    r6 = rotations.matrix_to_rot6d(rotations.matrix_from_yaw(yaw))
    pose = RNG.normal(size=(Bm, K, P))
    t0, r0 = np.zeros((Bm, 3)), identity_r6(Bm)
    f = frechet.motion_features(t, r6, pose, t0, r0, frame_stride=10)
    assert f.shape == (Bm, (K // 10) * (3 + ROT6D_DIM + P))
    # the same motions turned by 1 rad about z and moved 5 m
    Rz = rotations.matrix_from_yaw(np.full(Bm, 1.0))
    move = np.array([5.0, -2.0, 0.0])
    t2 = np.einsum("bij,bkj->bki", Rz, t) + move
    r2 = rotations.matrix_to_rot6d(Rz[:, None] @ rotations.rot6d_to_matrix(r6))
    f2 = frechet.motion_features(t2, r2, pose, t0 + move, rotations.matrix_to_rot6d(Rz), 10)
    assert np.allclose(f, f2, atol=1e-9)


def test_kinetic_features_of_a_joint_at_constant_velocity():
    j = np.zeros((1, 10, 2, 3))
    j[0, :, 0] = np.arange(10)[:, None] * np.array([0.1, 0.0, 0.0])     # 3 m/s horizontally at 30 FPS
    f = frechet.kinetic_features(j, fps=30.0)
    assert f.shape == (1, 6)
    assert np.allclose(f[0], [4.5, 0.0, 0.0, 0.0, 0.0, 0.0])           # ½ v² = 4.5, no vertical, no acceleration
    with pytest.raises(EvalInputError, match="K >= 3"):
        frechet.kinetic_features(j[:, :2])


# ---------------------------------------------------------------- diversity
def test_mean_pairwise_distance_of_samples():
    x = np.zeros((2, 3, 3))                                             # 2 conditions, 3 goal samples
    x[0, 1, 0], x[0, 2, 1] = 3.0, 4.0                                   # (0,0), (3,0), (0,4): distances 3, 4, 5
    assert np.allclose(diversity.mean_pairwise_distance(x), [4.0, 0.0])
    j = RNG.normal(size=(2, 4, K, 5, 3))
    assert diversity.mean_pairwise_distance(j).shape == (2,)
    with pytest.raises(EvalInputError, match="at least 2 samples"):
        diversity.mean_pairwise_distance(x[:, :1])
