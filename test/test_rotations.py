"""Rotation conversions: numpy and torch, against scipy as an independent reference."""
import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from demos_ros.core import rotations as rot

torch.set_num_threads(1)


def _random_aa(rng, n, max_angle=np.pi):
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = rng.uniform(0.0, max_angle, size=(n, 1))
    return axis * angle


def _special_aa(rng):
    """Identity, tiny angles, angles at and just below pi, along random axes."""
    axis = rng.normal(size=(8, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angles = np.array([0.0, 1e-12, 1e-8, 1e-4, np.pi - 1e-6, np.pi - 1e-9, np.pi, 1.0])
    aa = axis * angles[:, None]
    # axis-aligned pi rotations are the classic failure case of naive formulas
    aa = np.concatenate([aa, np.pi * np.eye(3), -np.pi * np.eye(3) * 0.999999], 0)
    return aa


def _same_rotation(aa_a, aa_b, atol):
    """Two rotation vectors describe the same rotation (robust to the +-axis ambiguity at pi)."""
    Ra = Rotation.from_rotvec(np.asarray(aa_a, np.float64)).as_matrix()
    Rb = Rotation.from_rotvec(np.asarray(aa_b, np.float64)).as_matrix()
    np.testing.assert_allclose(Ra, Rb, atol=atol)


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_axis_angle_to_matrix_matches_scipy(rng):
    aa = np.concatenate([_random_aa(rng, 200), _special_aa(rng)])
    R = rot.axis_angle_to_matrix(aa)
    np.testing.assert_allclose(R, Rotation.from_rotvec(aa).as_matrix(), atol=1e-12)
    Rt = rot.axis_angle_to_matrix(torch.from_numpy(aa))
    assert isinstance(Rt, torch.Tensor) and Rt.dtype == torch.float64
    np.testing.assert_allclose(Rt.numpy(), R, atol=1e-12)


def test_matrix_to_axis_angle_matches_scipy_near_zero_and_pi(rng):
    aa = np.concatenate([_random_aa(rng, 200), _special_aa(rng)])
    R = Rotation.from_rotvec(aa).as_matrix()
    for out in (rot.matrix_to_axis_angle(R), rot.matrix_to_axis_angle(torch.from_numpy(R)).numpy()):
        assert np.all(np.linalg.norm(out, axis=-1) <= np.pi + 1e-9)
        _same_rotation(out, aa, atol=1e-9)
        # away from pi the vector itself is unique
        away = np.linalg.norm(aa, axis=-1) < np.pi - 1e-3
        np.testing.assert_allclose(out[away], aa[away], atol=1e-9)
        # near pi the angle must still be right (to within the input precision)
        np.testing.assert_allclose(
            np.linalg.norm(out, axis=-1), Rotation.from_matrix(R).magnitude(), atol=1e-6
        )


def test_tiny_angles_are_exact(rng):
    aa = _random_aa(rng, 50, max_angle=1e-7)
    for x in (aa, torch.from_numpy(aa)):
        back = rot.matrix_to_axis_angle(rot.axis_angle_to_matrix(x))
        np.testing.assert_allclose(np.asarray(back), aa, rtol=1e-6, atol=1e-15)
        q = rot.axis_angle_to_quaternion(x)
        np.testing.assert_allclose(np.asarray(rot.quaternion_to_axis_angle(q)), aa, rtol=1e-6, atol=1e-15)


def test_identity_everywhere():
    I = np.eye(3)
    np.testing.assert_allclose(rot.axis_angle_to_matrix(np.zeros(3)), I, atol=0)
    np.testing.assert_allclose(rot.matrix_to_axis_angle(I), np.zeros(3), atol=0)
    np.testing.assert_allclose(rot.matrix_to_quaternion(I), [1, 0, 0, 0], atol=0)
    np.testing.assert_allclose(rot.quaternion_to_matrix(np.array([1.0, 0, 0, 0])), I, atol=0)
    np.testing.assert_allclose(rot.matrix_to_rot6d(I), [1, 0, 0, 0, 1, 0], atol=0)
    np.testing.assert_allclose(rot.rot6d_to_matrix(np.array([1.0, 0, 0, 0, 1, 0])), I, atol=0)


def test_quaternion_matches_scipy_and_is_canonical(rng):
    aa = np.concatenate([_random_aa(rng, 300), _special_aa(rng)])
    R = Rotation.from_rotvec(aa)
    ref = R.as_quat()[:, [3, 0, 1, 2]]  # scipy is (x, y, z, w)
    ref *= np.where(ref[:, :1] >= 0, 1.0, -1.0)
    for backend in (np.asarray, torch.from_numpy):
        q = np.asarray(rot.matrix_to_quaternion(backend(R.as_matrix())))
        assert np.all(q[:, 0] >= 0)
        np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
        # at w == 0 (exact pi) q and -q are both canonical: compare as rotations
        np.testing.assert_allclose(np.abs(np.sum(q * ref, -1)), 1.0, atol=1e-9)
        q2 = np.asarray(rot.axis_angle_to_quaternion(backend(aa)))
        np.testing.assert_allclose(np.abs(np.sum(q2 * ref, -1)), 1.0, atol=1e-9)
        np.testing.assert_allclose(
            np.asarray(rot.quaternion_to_matrix(backend(q))), R.as_matrix(), atol=1e-12
        )


def test_axis_angle_beyond_pi_is_wrapped(rng):
    aa = _random_aa(rng, 50) * 1.9  # angles up to 1.9 pi
    out = rot.quaternion_to_axis_angle(rot.axis_angle_to_quaternion(aa))
    assert np.all(np.linalg.norm(out, axis=-1) <= np.pi + 1e-9)
    _same_rotation(out, aa, atol=1e-9)


def test_rot6d_convention_and_round_trip(rng):
    aa = np.concatenate([_random_aa(rng, 100), _special_aa(rng)])
    R = Rotation.from_rotvec(aa).as_matrix()
    r6 = rot.matrix_to_rot6d(R)
    # documented convention: the first two columns of R
    np.testing.assert_array_equal(r6[:, :3], R[:, :, 0])
    np.testing.assert_array_equal(r6[:, 3:], R[:, :, 1])
    np.testing.assert_allclose(rot.rot6d_to_matrix(r6), R, atol=1e-12)
    np.testing.assert_allclose(rot.axis_angle_to_rot6d(aa), r6, atol=1e-12)
    _same_rotation(rot.rot6d_to_axis_angle(r6), aa, atol=1e-9)
    # Gram-Schmidt of a perturbed, unnormalised 6-D vector is a proper rotation
    noisy = torch.from_numpy(3.0 * r6 + 0.1 * rng.normal(size=r6.shape))
    Rn = rot.rot6d_to_matrix(noisy).numpy()
    np.testing.assert_allclose(Rn @ np.swapaxes(Rn, -1, -2), np.broadcast_to(np.eye(3), Rn.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(Rn), 1.0, atol=1e-12)
    # first column keeps the direction of a1
    a1 = noisy.numpy()[:, :3]
    np.testing.assert_allclose(Rn[:, :, 0], a1 / np.linalg.norm(a1, axis=-1, keepdims=True), atol=1e-12)


def test_batch_dims_and_dtypes_are_preserved(rng):
    aa = _random_aa(rng, 24).reshape(2, 3, 4, 3)
    for x in (aa.astype(np.float32), torch.from_numpy(aa).float(), aa, torch.from_numpy(aa)):
        R = rot.axis_angle_to_matrix(x)
        assert tuple(R.shape) == (2, 3, 4, 3, 3)
        assert R.dtype == x.dtype and type(R) is type(x)
        outs = {
            "aa": rot.matrix_to_axis_angle(R),
            "q": rot.matrix_to_quaternion(R),
            "r6": rot.matrix_to_rot6d(R),
            "yaw": rot.yaw_of_matrix(R),
        }
        shapes = {"aa": (3,), "q": (4,), "r6": (6,), "yaw": ()}
        for k, v in outs.items():
            assert tuple(v.shape) == (2, 3, 4) + shapes[k], k
            assert v.dtype == x.dtype and type(v) is type(x), k
        tol = 1e-4 if x.dtype in (np.float32, torch.float32) else 1e-10
        np.testing.assert_allclose(np.asarray(rot.rot6d_to_matrix(outs["r6"])), np.asarray(R), atol=tol)
        np.testing.assert_allclose(np.asarray(rot.quaternion_to_matrix(outs["q"])), np.asarray(R), atol=tol)


def test_float32_near_pi_is_accurate(rng):
    aa = _random_aa(rng, 100, max_angle=np.pi)
    aa[:50] *= (np.pi - 1e-6) / np.linalg.norm(aa[:50], axis=-1, keepdims=True)
    R32 = Rotation.from_rotvec(aa).as_matrix().astype(np.float32)
    out = rot.matrix_to_axis_angle(torch.from_numpy(R32))
    _same_rotation(out.double().numpy(), aa, atol=1e-5)


def test_yaw_round_trip_and_forward_axis(rng):
    yaw = rng.uniform(-np.pi, np.pi, size=64)
    R = rot.matrix_from_yaw(yaw)
    np.testing.assert_allclose(R, Rotation.from_euler("z", yaw[:, None]).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(rot.yaw_of_matrix(R), yaw, atol=1e-12)
    # intrinsic yaw-pitch-roll (R = Rz Ry Rx): a pitched/rolled body keeps the heading of its forward (x) axis
    tilt = Rotation.from_euler("ZYX", np.stack([yaw, rng.uniform(-1, 1, 64), rng.uniform(-1, 1, 64)], -1))
    np.testing.assert_allclose(rot.yaw_of_matrix(tilt.as_matrix()), yaw, atol=1e-12)
    Rt = rot.matrix_from_yaw(torch.from_numpy(yaw).float())
    assert Rt.dtype == torch.float32
    np.testing.assert_allclose(rot.yaw_of_matrix(Rt).numpy(), yaw, atol=1e-5)
    # body forward along y: heading is that of the second column
    np.testing.assert_allclose(rot.yaw_of_matrix(R, forward_axis=1), np.angle(np.exp(1j * (yaw + np.pi / 2))), atol=1e-12)
    with pytest.raises(ValueError):
        rot.yaw_of_matrix(R, forward_axis=2)


def _wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def test_body_heading_upright_is_the_yaw_of_x(rng):
    """Standing, walking, leaning: the body heading is the yaw of its forward axis."""
    yaw = rng.uniform(-np.pi, np.pi, size=64)
    lean = Rotation.from_euler("ZYX", np.stack([yaw, rng.uniform(-0.4, 0.4, 64), rng.uniform(-0.3, 0.3, 64)], -1))
    R = Rotation.from_euler("z", yaw[:, None]).as_matrix()
    np.testing.assert_allclose(rot.body_heading(R), yaw, atol=1e-12)
    np.testing.assert_allclose(rot.body_heading(R), rot.yaw_of_matrix(R), atol=1e-12)
    # leaning forward/back (pitch) never turns the heading
    pitch_only = Rotation.from_euler("ZY", np.stack([yaw, rng.uniform(-1.5, 1.5, 64)], -1)).as_matrix()
    np.testing.assert_allclose(_wrap(rot.body_heading(pitch_only) - yaw), 0.0, atol=1e-9)
    assert np.abs(_wrap(rot.body_heading(lean.as_matrix()) - yaw)).max() < 0.2


def test_body_heading_lying_on_the_back_points_from_head_to_feet():
    # x (forward, out of the chest) points up, y (left) along world +x: the head (z) points along world +y
    R = rot.rot6d_to_matrix(np.array([0.0, 0, 1, 1, 0, 0]))
    np.testing.assert_allclose(R[:, 2], [0, 1, 0], atol=1e-12)
    assert rot.body_heading(R) == pytest.approx(-np.pi / 2)      # towards the feet: world -y
    assert rot.yaw_of_matrix(R) == pytest.approx(0.0)               # the x-axis yaw is meaningless here
    # face down: x points down, head along +y -> heading towards the head
    prone = Rotation.from_euler("ZY", [np.pi / 2, np.pi / 2]).as_matrix()
    np.testing.assert_allclose(prone[:, 0], [0, 0, -1], atol=1e-12)
    assert rot.body_heading(prone) == pytest.approx(np.pi / 2)
    assert rot.body_heading(torch.tensor(R)).item() == pytest.approx(-np.pi / 2)


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5, np.pi])
def test_body_heading_is_continuous_while_lying_down(yaw):
    """Sitting, reclining back onto a bed, lying, then rolling onto a side: no jump, and the
    heading keeps the sitting direction throughout the recline (yaw_of_matrix jumps at 90 deg)."""
    recline = np.linspace(0.0, np.pi / 2, 181)                     # 0 = upright, pi/2 = on the back
    roll = np.linspace(0.0, np.pi / 2, 91)                          # then onto the left side
    frames = [Rotation.from_euler("ZY", [yaw, -r]) for r in recline]
    frames += [Rotation.from_euler("ZYZ", [yaw, -np.pi / 2, q]) for q in roll]
    R = np.stack([f.as_matrix() for f in frames])
    h = rot.body_heading(R)
    assert np.abs(np.diff(np.unwrap(h))).max() < np.radians(2.0)
    np.testing.assert_allclose(_wrap(h[: len(recline)] - yaw), 0.0, atol=1e-9)
    assert np.isfinite(h).all()


def test_body_heading_defined_for_every_orientation(rng):
    R = Rotation.random(20000, random_state=1).as_matrix()
    h = rot.body_heading(R)
    assert np.isfinite(h).all() and (np.abs(h) <= np.pi).all()
    # exactly on the head-down degenerate set (world z = (x_z, 0, -x_z^2) in body coordinates)
    # the heading comes from the left axis: y = world +y gives heading 0
    c = np.sqrt((np.sqrt(5) - 1) / 2)                               # x_z, with x_z^2 + x_z^4 = 1
    theta = np.arctan2(-c, -c * c)
    Rd = Rotation.from_euler("y", theta).as_matrix()
    np.testing.assert_allclose(Rd[2], [c, 0.0, -c * c], atol=1e-12)
    assert rot.body_heading(Rd) == pytest.approx(0.0, abs=1e-9)
    assert np.isfinite(rot.body_heading(Rd))


def test_wrong_shape_raises_typed_error():
    with pytest.raises(rot.RotationShapeError, match=r"\(\.\.\., 3, 3\)"):
        rot.matrix_to_axis_angle(np.zeros((4, 3)))
    with pytest.raises(rot.RotationShapeError):
        rot.rot6d_to_matrix(torch.zeros(5))


@pytest.mark.parametrize(
    "fn,make",
    [
        (rot.axis_angle_to_matrix, lambda: torch.zeros(4, 3)),
        (rot.matrix_to_axis_angle, lambda: torch.eye(3).repeat(4, 1, 1)),
        (rot.matrix_to_quaternion, lambda: torch.eye(3).repeat(4, 1, 1)),
        (rot.axis_angle_to_quaternion, lambda: torch.zeros(4, 3)),
        (rot.quaternion_to_axis_angle, lambda: torch.tensor([[1.0, 0, 0, 0]]).repeat(4, 1)),
        (rot.rot6d_to_axis_angle, lambda: torch.tensor([[1.0, 0, 0, 0, 1, 0]]).repeat(4, 1)),
        (rot.axis_angle_to_rot6d, lambda: torch.zeros(4, 3)),
        (rot.matrix_to_axis_angle, lambda: torch.from_numpy(
            Rotation.from_rotvec(np.pi * np.eye(3)).as_matrix()).float()),
    ],
)
def test_gradients_are_finite_at_identity_and_pi(fn, make):
    x = make().requires_grad_(True)
    y = fn(x)
    w = torch.linspace(0.5, 1.5, y.numel()).reshape(y.shape)
    (y * w).sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()


def test_axis_angle_to_matrix_gradient_matches_finite_differences():
    x = torch.tensor([[1e-9, -2e-9, 5e-10], [0.3, -0.2, 0.9]], dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rot.axis_angle_to_matrix, (x,))
    q = torch.tensor([[0.9, 0.1, -0.3, 0.2]], dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rot.quaternion_to_axis_angle, (q,))
