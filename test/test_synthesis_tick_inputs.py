"""Live tick inputs equal the training samples' inputs (`demos_ros.core.synthesis.tick_inputs`)."""
import dataclasses

import numpy as np
import pytest
import torch
from torch.utils.data import default_collate

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset, nearest_points
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive_batch
from demos_ros.core.perception.cloud import voxel_downsample
from demos_ros.core.synthesis.tick_inputs import BodyState, TickScene, tick_inputs
from scene_clouds import box_surface_cloud, floor_cloud


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("tick") / "ds"
    cfg = DatasetConfig(motion_seconds=3.0, test_fraction=0.5, stride=20)
    generate_dataset(out, num_scenes=2, motions_per_scene=1, seed=5, workers=1, source="synthetic", cfg=cfg,
                     progress=False)
    return out


def test_a_tick_sees_what_a_training_sample_shows(dataset):
    ds = DemosDataset(dataset, "train", crop_points=64, perception="compute")
    idx = [0, len(ds) - 1]
    items = [ds[i] for i in idx]
    batch = default_collate(items)
    B = len(idx)
    latent = torch.randn(B, 32, generator=torch.Generator().manual_seed(0))     # any θp: passed through
    batch["latent0"] = latent
    batch = {k: v for k, v in batch.items() if k not in ("pose", "pose0")}         # the future is not an input
    want, want_frame = network_inputs(batch, None, 64)
    reader = DatasetReader(dataset)
    scene = TickScene.from_points(np.asarray(reader.scene_cloud(int(items[0]["scene"]))), crop_voxel=0.0)
    assert all(int(s["scene"]) == int(items[0]["scene"]) for s in items)
    bodies = BodyState(t=batch["t0"].numpy(), r6=batch["r0"].numpy(), betas=batch["betas"].numpy(),
                       latent=latent.numpy(), hand=batch["hand0"].numpy().reshape(B, 24),
                       phase=batch["phase0"].numpy())
    got, frame = tick_inputs(scene, bodies, batch["goal_t"].numpy(), batch["goal_r"].numpy(), num_points=64)
    assert torch.allclose(frame.origin, want_frame.origin) and torch.allclose(frame.heading, want_frame.heading)
    for name in ("r0", "start_pose", "goal_t", "goal_r", "sap", "bep", "points"):
        assert torch.allclose(getattr(got, name), getattr(want, name), atol=1e-5), name
    for name in ("sap_mask", "bep_mask", "points_mask"):
        assert torch.equal(getattr(got, name), getattr(want, name)), name


def test_bad_bodies_are_refused_with_the_field_named():
    with pytest.raises(ValueError, match="latent"):
        BodyState(t=np.zeros((1, 3)), r6=np.array([[1, 0, 0, 0, 1, 0.0]]), betas=np.zeros((1, 10)),
                  latent=np.full((1, 32), np.nan), hand=np.zeros((1, 24)), phase=np.zeros(1))
    with pytest.raises(ValueError, match="hand"):
        BodyState(t=np.zeros((1, 3)), r6=np.array([[1, 0, 0, 0, 1, 0.0]]), betas=np.zeros((1, 10)),
                  latent=np.zeros((1, 32)), hand=np.zeros((1, 12)), phase=np.zeros(1))


def _room_like_cloud(seed: int) -> np.ndarray:
    """A noisy floor with a box and a 'person' column at a seed-dependent place, shuffled."""
    rng = np.random.default_rng(seed)
    px, py = rng.uniform(1.0, 4.0), rng.uniform(-0.5, 0.5)
    pts = np.concatenate([floor_cloud(step=0.03), box_surface_cloud((2.0, 0.3, 0.0), (2.8, 0.9, 0.45), 0.03),
                          box_surface_cloud((px, py, 0.0), (px + 0.3, py + 0.3, 1.7), 0.03)])
    pts = pts + rng.normal(0.0, 0.005, pts.shape)
    return pts[rng.permutation(len(pts))].astype(np.float32)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("voxel", [0.1, 0.15])                    # nested (2 x 0.05) and not nested
def test_the_indexed_scene_equals_the_straightforward_one(seed, voxel):
    pts = _room_like_cloud(seed)
    cfg = PerceptionConfig(voxel_size=voxel, K1=500, K2=4000)
    scene = TickScene.from_points(pts, cfg, crop_voxel=0.05)
    maps = SceneCloud.from_points(pts, cfg)                                      # every point, once per voxel size
    crop = SceneCloud.from_points(voxel_downsample(pts, 0.05), dataclasses.replace(cfg, voxel_size=0.0))
    for got, want in ((scene.perception, maps), (scene.crop, crop)):
        for a in "xyz":
            np.testing.assert_array_equal(getattr(got, a), getattr(want, a))
    roots = np.array([[0.5, 0.0, 0.9], [3.0, 0.2, 0.9]])
    yaws = np.array([0.3, -2.0])
    p, q = perceive_batch(scene.perception, roots, yaws, cfg), perceive_batch(maps, roots, yaws, cfg)
    for name in ("sap", "sap_mask", "bep", "bep_mask"):
        np.testing.assert_array_equal(getattr(p, name), getattr(q, name), err_msg=name)
    for r in roots:
        for a, b in zip(nearest_points(scene.crop, r, 300), nearest_points(crop, r, 300)):
            np.testing.assert_array_equal(a, b)
