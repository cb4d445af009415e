"""Network inputs in the heading-aligned body frame: the conversion, its inverse, its invariance,
and a batch of a generated dataset."""
import math

import pytest
import torch

from demos_ros.core import rotations
from demos_ros.core.nets.inputs import InputError, body_frame, network_inputs, to_body, to_world
from nets_samples import K, synthetic_batch

torch.set_num_threads(1)


def test_to_world_inverts_to_body():
    b = synthetic_batch(B=5)
    frame = body_frame(b["t0"], b["r0"])
    tb, rb = to_body(frame, b["route_t"], b["route_r"])
    tw, rw = to_world(frame, tb, rb)
    torch.testing.assert_close(tw, b["route_t"], atol=1e-5, rtol=0)
    torch.testing.assert_close(rw, b["route_r"], atol=1e-6, rtol=0)
    # the current body sits at the origin, facing +x, with its own tilt kept
    t0b, r0b = to_body(frame, b["t0"][:, None], b["r0"])
    assert t0b.abs().max() < 1e-6
    R = rotations.rot6d_to_matrix(r0b)
    torch.testing.assert_close(rotations.body_heading(R), torch.zeros(5), atol=1e-5, rtol=0)


def _turn_sample(b, angle, shift):
    Rz = rotations.matrix_from_yaw(torch.tensor(angle))
    out = dict(b)
    for key in ("t0", "goal_t", "route_t", "cloud"):
        out[key] = b[key] @ Rz.T + shift
    for key in ("r0", "goal_r", "route_r"):
        cols = b[key].reshape(*b[key].shape[:-1], 2, 3)
        out[key] = (cols @ Rz.T).reshape(b[key].shape)
    return out


@pytest.mark.parametrize("angle", [0.7, -2.9, math.pi / 2])
def test_body_frame_inputs_do_not_change_when_the_sample_turns_and_moves(angle):
    b = synthetic_batch(B=4, seed=3)
    x, _ = network_inputs(b)
    y, frame = network_inputs(_turn_sample(b, angle, torch.tensor([4.0, -7.0, 0.5])))
    for name in ("r0", "goal_t", "goal_r", "route_t", "route_r", "points", "start_pose", "sap", "bep"):
        torch.testing.assert_close(getattr(y, name), getattr(x, name), atol=2e-5, rtol=0, msg=name)
    # and the outputs go back to the turned world
    t, _ = to_world(frame, y.route_t)
    torch.testing.assert_close(t, _turn_sample(b, angle, torch.tensor([4.0, -7.0, 0.5]))["route_t"], atol=2e-5, rtol=0)


def test_inputs_shapes_and_missing_latents():
    b = synthetic_batch(B=2)
    x, _ = network_inputs(b, num_points=50)
    assert x.start_pose.shape == (2, 56) and x.pose.shape == (2, K, 56)
    assert x.points.shape == (2, 50, 3) and x.points_mask.dtype == torch.bool
    assert x.state.dtype == torch.int64
    del b["latent0"], b["latent"]
    with pytest.raises(InputError, match="latent0.*prior"):
        network_inputs(b)


def test_a_generated_dataset_batch_converts(tmp_path):
    """A 1-scene synthetic dataset with latents, stored maps and a cloud crop, read by DemosDataset."""
    from torch.utils.data import DataLoader

    from demos_ros.core.body.prior import VPoser
    from demos_ros.core.dataset.config import DatasetConfig
    from demos_ros.core.dataset.generate import generate_dataset
    from demos_ros.core.dataset.torch_dataset import DemosDataset

    torch.manual_seed(0)
    prior = VPoser().eval()
    ckpt = prior.save(tmp_path / "prior.pt")
    cfg = DatasetConfig(motion_seconds=4.0, test_fraction=0.0, prior_checkpoint=str(ckpt), precompute_perception=True)
    generate_dataset(tmp_path / "ds", 1, 1, seed=1, workers=1, source="synthetic", cfg=cfg, progress=False)
    batch = next(iter(DataLoader(DemosDataset(tmp_path / "ds", "train", crop_points=128, perception="stored"),
                                 batch_size=3)))
    x, frame = network_inputs(batch)
    assert x.route_t.shape == (3, K, 3) and x.sap.shape == (3, 36, 18) and x.points.shape == (3, 128, 3)
    # the first future pelvis is a step ahead of the origin, and mapped back it is the recorded one
    assert x.route_t[:, 0].norm(dim=-1).max() < 0.2
    torch.testing.assert_close(to_world(frame, x.route_t)[0], batch["route_t"], atol=1e-5, rtol=0)
    # without stored latents the prior's encoder gives the same θp
    no_latent = {k: v for k, v in batch.items() if k not in ("latent0", "latent")}
    z, _ = network_inputs(no_latent, prior=prior)
    torch.testing.assert_close(z.pose, x.pose, atol=1e-5, rtol=1e-5)
