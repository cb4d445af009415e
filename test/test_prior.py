"""Pose prior: VPoser v2 weight layout, checkpoint loading, training."""
import logging

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from scipy.spatial.transform import Rotation

from demos_ros.core.body import prior as vp

torch.set_num_threads(1)

# VPoser v2 (V02_05) parameter names and shapes, written out from the published
# architecture so that a change of the module tree breaks this test.
V2_SHAPES = {
    "encoder_net.1.weight": (63,), "encoder_net.1.bias": (63,),
    "encoder_net.1.running_mean": (63,), "encoder_net.1.running_var": (63,),
    "encoder_net.1.num_batches_tracked": (),
    "encoder_net.2.weight": (512, 63), "encoder_net.2.bias": (512,),
    "encoder_net.4.weight": (512,), "encoder_net.4.bias": (512,),
    "encoder_net.4.running_mean": (512,), "encoder_net.4.running_var": (512,),
    "encoder_net.4.num_batches_tracked": (),
    "encoder_net.6.weight": (512, 512), "encoder_net.6.bias": (512,),
    "encoder_net.7.weight": (512, 512), "encoder_net.7.bias": (512,),
    "encoder_net.8.mu.weight": (32, 512), "encoder_net.8.mu.bias": (32,),
    "encoder_net.8.logvar.weight": (32, 512), "encoder_net.8.logvar.bias": (32,),
    "decoder_net.0.weight": (512, 32), "decoder_net.0.bias": (512,),
    "decoder_net.3.weight": (512, 512), "decoder_net.3.bias": (512,),
    "decoder_net.5.weight": (126, 512), "decoder_net.5.bias": (126,),
}


class _HyperParams:
    """Stands in for the pickled config object a Lightning checkpoint carries."""

    def __init__(self):
        self.latentD = 32


def _random_v2_state(seed=0):
    g = torch.Generator().manual_seed(seed)
    state = {}
    for k, shape in V2_SHAPES.items():
        if k.endswith("num_batches_tracked"):
            state[k] = torch.tensor(1000, dtype=torch.long)
        elif k.endswith("running_var"):
            state[k] = 0.5 + torch.rand(shape, generator=g)
        else:
            fan_in = shape[-1] if len(shape) == 2 else 1
            state[k] = torch.randn(shape, generator=g) / np.sqrt(fan_in)
    return state


def _write_lightning_ckpt(path, state, extra_object=None):
    """A file in the layout VPoser v2 training writes (PyTorch Lightning)."""
    blob = {
        "epoch": 13,
        "global_step": 123456,
        "pytorch-lightning_version": "1.2.0",
        "state_dict": {**{"vp_model." + k: v for k, v in state.items()},
                       # the trainer also stores its body model's buffers
                       "bm_train.f": torch.zeros(10, 3, dtype=torch.long)},
        "hyper_parameters": {"latentD": 32} if extra_object is None else extra_object,
    }
    torch.save(blob, path)


def _reference_decode(state, z):
    """Independent VPoser v2 decoder from raw tensors (row-major 3x2 6-D layout)."""
    h = F.leaky_relu(F.linear(z, state["decoder_net.0.weight"], state["decoder_net.0.bias"]))
    h = F.leaky_relu(F.linear(h, state["decoder_net.3.weight"], state["decoder_net.3.bias"]))
    d = F.linear(h, state["decoder_net.5.weight"], state["decoder_net.5.bias"]).view(-1, 3, 2)
    b1 = F.normalize(d[:, :, 0], dim=1)
    b2 = F.normalize(d[:, :, 1] - (b1 * d[:, :, 1]).sum(1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=1)
    return torch.stack([b1, b2, b3], dim=-1).view(z.shape[0], 21, 3, 3)


def _reference_encode_mean(state, pose):
    x = pose.reshape(pose.shape[0], -1)
    x = F.batch_norm(x, state["encoder_net.1.running_mean"], state["encoder_net.1.running_var"],
                     state["encoder_net.1.weight"], state["encoder_net.1.bias"], False)
    x = F.leaky_relu(F.linear(x, state["encoder_net.2.weight"], state["encoder_net.2.bias"]))
    x = F.batch_norm(x, state["encoder_net.4.running_mean"], state["encoder_net.4.running_var"],
                     state["encoder_net.4.weight"], state["encoder_net.4.bias"], False)
    x = F.linear(x, state["encoder_net.6.weight"], state["encoder_net.6.bias"])
    x = F.linear(x, state["encoder_net.7.weight"], state["encoder_net.7.bias"])
    mu = F.linear(x, state["encoder_net.8.mu.weight"], state["encoder_net.8.mu.bias"])
    scale = F.softplus(F.linear(x, state["encoder_net.8.logvar.weight"], state["encoder_net.8.logvar.bias"]))
    return mu, scale


def test_parameter_names_match_vposer_v2():
    model_shapes = {k: tuple(v.shape) for k, v in vp.VPoser().state_dict().items()}
    assert model_shapes == V2_SHAPES


def test_lightning_checkpoint_loads_and_decodes_like_vposer(tmp_path, caplog):
    state = _random_v2_state()
    ckpt = tmp_path / "V02_05_epoch=13_val_loss=0.03.ckpt"
    _write_lightning_ckpt(ckpt, state)
    with caplog.at_level(logging.INFO):
        model = vp.VPoser.from_checkpoint(ckpt)
    assert not model.training
    z = torch.randn(16, 32, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        R = model.decode_matrot(z)
        aa = model.decode(z)
        R_ref = _reference_decode(state, z)
    np.testing.assert_allclose(R.numpy(), R_ref.numpy(), atol=1e-6)
    # axis-angle output: the same rotations (scipy as the independent converter)
    got = Rotation.from_rotvec(aa.reshape(-1, 3).double().numpy()).as_matrix()
    np.testing.assert_allclose(got, R_ref.reshape(-1, 3, 3).double().numpy(), atol=1e-5)
    assert aa.shape == (16, 21, 3)
    # encoder: eval-mode BatchNorm with the stored running statistics
    pose = torch.randn(8, 21, 3, generator=torch.Generator().manual_seed(2)) * 0.3
    with torch.no_grad():
        q = model.encode(pose)
        mu, scale = _reference_encode_mean(state, pose)
    np.testing.assert_allclose(q.loc.numpy(), mu.numpy(), atol=1e-5)
    np.testing.assert_allclose(q.scale.numpy(), scale.numpy(), atol=1e-5)


def test_plain_state_dict_and_experiment_directory(tmp_path):
    state = _random_v2_state(seed=3)
    plain = tmp_path / "vposer_plain.pt"
    torch.save(state, plain)
    model = vp.VPoser.from_checkpoint(plain)
    for k, v in state.items():
        assert torch.equal(model.state_dict()[k], v.to(model.state_dict()[k].dtype)), k
    expdir = tmp_path / "V02_05"
    (expdir / "snapshots").mkdir(parents=True)
    _write_lightning_ckpt(expdir / "snapshots" / "V02_05_epoch=08.ckpt", state)
    m2 = vp.VPoser.from_checkpoint(expdir)
    z = torch.zeros(1, 32)
    with torch.no_grad():
        assert torch.allclose(m2.decode_matrot(z), model.decode_matrot(z))


def test_mismatched_checkpoint_names_missing_and_unexpected_keys(tmp_path):
    state = _random_v2_state()
    del state["decoder_net.3.weight"]
    state["decoder_net.9.weight"] = torch.zeros(3)
    bad = tmp_path / "bad.ckpt"
    _write_lightning_ckpt(bad, state)
    with pytest.raises(vp.PriorCheckpointError) as err:
        vp.VPoser.from_checkpoint(bad)
    assert "decoder_net.3.weight" in str(err.value) and "decoder_net.9.weight" in str(err.value)
    with pytest.raises(vp.PriorCheckpointError, match="does not exist"):
        vp.VPoser.from_checkpoint(tmp_path / "nope.ckpt")
    torch.save({"something": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(vp.PriorCheckpointError, match="no VPoser v2 weights"):
        vp.VPoser.from_checkpoint(tmp_path / "other.pt")


def test_pickled_objects_need_trust(tmp_path):
    state = _random_v2_state()
    ckpt = tmp_path / "with_hparams.ckpt"
    _write_lightning_ckpt(ckpt, state, extra_object=_HyperParams())
    with pytest.raises(vp.PriorCheckpointError, match="trust_file=True"):
        vp.VPoser.from_checkpoint(ckpt)
    model = vp.VPoser.from_checkpoint(ckpt, trust_file=True)
    assert torch.equal(model.decoder_net[5].bias, state["decoder_net.5.bias"])


def test_decode_and_sample_shapes_and_errors():
    model = vp.VPoser().eval()
    aa = model.sample(5, generator=torch.Generator().manual_seed(0))
    assert aa.shape == (5, 21, 3)
    R = model.decode_matrot(torch.randn(5, 32))
    assert R.shape == (5, 21, 3, 3)
    eye = torch.eye(3).expand_as(R)
    assert torch.allclose(R @ R.transpose(-1, -2), eye, atol=1e-5)
    with pytest.raises(ValueError, match="theta_p"):
        model.decode(torch.zeros(2, 31))
    with pytest.raises(ValueError, match="pose_body"):
        model.encode(torch.zeros(2, 22, 3))


def _synthetic_poses(n, rng):
    """Poses on a 2-parameter manifold (a gait-like cycle and a crouch), plus small noise."""
    phase = rng.uniform(0, 2 * np.pi, n)
    crouch = rng.uniform(0, 1, n)
    base = rng.normal(scale=0.6, size=(3, 21, 3))
    poses = (np.sin(phase)[:, None, None] * base[0] + np.cos(phase)[:, None, None] * base[1]
             + crouch[:, None, None] * base[2])
    return (poses + rng.normal(scale=0.02, size=poses.shape)).astype(np.float32)


def test_train_prior_reduces_loss_and_reconstruction_error():
    rng = np.random.default_rng(0)
    poses = _synthetic_poses(512, rng)
    cfg = vp.PriorTrainConfig(epochs=8, batch_size=64, num_neurons=128, seed=0)
    torch.manual_seed(0)
    untrained = vp.VPoser(num_neurons=128).eval()
    model, history = vp.train_prior(poses, cfg)
    assert len(history) == cfg.epochs
    first, last = history[0]["loss"], history[-1]["loss"]
    print(f"prior training loss: epoch 0 {first:.4f} -> epoch {cfg.epochs - 1} {last:.4f}; "
          f"geodesic {history[0]['geodesic']:.4f} -> {history[-1]['geodesic']:.4f} rad")
    assert last < 0.5 * first
    P = torch.from_numpy(poses)
    R_gt = torch.from_numpy(Rotation.from_rotvec(poses.reshape(-1, 3).astype(np.float64))
                            .as_matrix().astype(np.float32)).view(-1, 21, 3, 3)
    with torch.no_grad():
        err_trained = vp.geodesic_angle(model.decode_matrot(model.encode(P).loc), R_gt).mean()
        err_untrained = vp.geodesic_angle(untrained.decode_matrot(untrained.encode(P).loc), R_gt).mean()
    print(f"mean geodesic reconstruction error: untrained {err_untrained:.3f} rad, trained {err_trained:.3f} rad")
    assert err_trained < 0.5 * err_untrained


def test_trained_prior_round_trips_through_save(tmp_path):
    poses = _synthetic_poses(128, np.random.default_rng(1))
    model, _ = vp.train_prior(poses, vp.PriorTrainConfig(epochs=1, batch_size=64, num_neurons=64))
    path = model.save(tmp_path / "prior" / "own_prior.pt")
    loaded = vp.VPoser.from_checkpoint(path)
    assert loaded.num_neurons == 64 and loaded.latent_dim == 32
    z = torch.randn(4, 32)
    with torch.no_grad():
        torch.testing.assert_close(loaded.decode(z), model.decode(z))


def test_train_prior_rejects_bad_input():
    with pytest.raises(ValueError, match=r"\(N, 21, 3\)"):
        vp.train_prior(np.zeros((10, 20, 3)), vp.PriorTrainConfig(epochs=1))
    with pytest.raises(ValueError, match="NaN"):
        vp.train_prior(np.full((10, 21, 3), np.nan), vp.PriorTrainConfig(epochs=1))
    with pytest.raises(ValueError):
        vp.PriorTrainConfig(epochs=0)


def test_split_hand_pca():
    theta_h = np.arange(48.0).reshape(2, 24)
    left, right = vp.split_hand_pca(theta_h)
    np.testing.assert_array_equal(left, theta_h[:, :12])
    np.testing.assert_array_equal(right, theta_h[:, 12:])
    with pytest.raises(ValueError, match="24"):
        vp.split_hand_pca(np.zeros(12))


def test_vposer_is_a_pose_prior_for_the_body_model():
    """theta_p (B, 32) through the body model equals its decoded axis-angle pose."""
    model_mod = pytest.importorskip("demos_ros.core.body.model")
    body = model_mod.BodyModel.from_config()
    prior = vp.VPoser.from_state_dict(_random_v2_state(seed=7))
    theta_p = 0.5 * torch.randn(2, 32, generator=torch.Generator().manual_seed(3))
    t = torch.tensor([[0.0, 0.0, 1.0], [1.0, 2.0, 1.0]])
    r = torch.zeros(2, 3)
    with torch.no_grad():
        via_latent = body.forward(model_mod.BodyParams(t=t, r=r, body_pose=theta_p), prior=prior)
        via_aa = body.forward(model_mod.BodyParams(t=t, r=r, body_pose=prior.decode(theta_p)))
    assert via_latent.vertices.shape == (2, body.num_vertices, 3)
    torch.testing.assert_close(via_latent.vertices, via_aa.vertices)


def test_train_prior_is_deterministic_and_leaves_global_rng_alone():
    poses = _synthetic_poses(128, np.random.default_rng(2))
    cfg = vp.PriorTrainConfig(epochs=2, batch_size=64, num_neurons=64, seed=5)
    state = torch.random.get_rng_state()
    _, h1 = vp.train_prior(poses, cfg)
    assert torch.equal(torch.random.get_rng_state(), state)
    _, h2 = vp.train_prior(poses, cfg)
    assert h1 == h2
