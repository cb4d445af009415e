"""Scene cloud ingest: input forms, non-finite points, voxel down-sampling, exact kNN, config."""
import math

import numpy as np
import pytest

from demos_ros.core.config import ConfigError, load_section, shipped_config_files
from demos_ros.core.perception import (
    CloudError,
    PerceptionConfig,
    PoseError,
    SceneCloud,
    perceive,
    voxel_downsample_indices,
)


def voxel_keys_reference(pts, v):
    """Voxel of each point, as documented: floor(float32(p) * float32(1/v))."""
    inv = np.float32(1.0 / v)
    return [tuple(math.floor(float(np.float32(c) * inv)) for c in p) for p in pts]


@pytest.mark.parametrize("dense_max_cells", [8_000_000, 1])  # dense grid and sort fallback
def test_voxel_downsampling_keeps_one_real_point_per_occupied_voxel(dense_max_cells):
    rng = np.random.default_rng(0)
    pts = np.concatenate([
        rng.uniform([-3, -2, -0.5], [4, 2, 2.5], size=(4000, 3)),
        rng.normal([1, 1, 1], 0.05, size=(2000, 3)),  # a dense clump: many points per voxel
    ]).astype(np.float32)
    v = 0.1
    x, y, z = (np.ascontiguousarray(pts[:, i]) for i in range(3))
    idx = voxel_downsample_indices(x, y, z, v, dense_max_cells)
    keys_all = voxel_keys_reference(pts, v)
    kept = [keys_all[i] for i in idx]
    assert len(set(kept)) == len(kept)  # one point per voxel
    assert set(kept) == set(keys_all)  # every occupied voxel represented
    assert len(idx) < len(pts)
    assert len(np.unique(idx)) == len(idx) and idx.min() >= 0 and idx.max() < len(pts)


def test_scene_cloud_input_forms_and_non_finite_points():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-2, 2, size=(500, 3))
    bad = pts.copy()
    bad[[3, 70]] = np.nan
    bad[100, 1] = np.inf
    cfg = PerceptionConfig(voxel_size=0.0)
    a = SceneCloud.from_points(bad, cfg)  # float64 (N,3)
    b = SceneCloud(bad[:, 0], bad[:, 1], bad[:, 2], cfg)  # three arrays
    assert a.n_input == 500 and a.n_finite == 497 and len(a) == 497
    np.testing.assert_array_equal(a.points, b.points)
    for arr in (a.x, a.y, a.z):
        assert arr.dtype == np.float32 and arr.flags["C_CONTIGUOUS"]
    expected = np.delete(pts, [3, 70, 100], axis=0).astype(np.float32)
    assert sorted(map(tuple, a.points)) == sorted(map(tuple, expected))


@pytest.mark.parametrize(
    "bad",
    [np.zeros((5, 2)), np.zeros(6), np.array([["a", "b", "c"]])],
)
def test_scene_cloud_rejects_bad_shapes(bad):
    with pytest.raises(CloudError):
        SceneCloud.from_points(bad)


def test_scene_cloud_rejects_mismatched_arrays():
    with pytest.raises(CloudError, match="same length"):
        SceneCloud(np.zeros(3), np.zeros(4), np.zeros(3))


def test_perceive_rejects_bad_poses():
    cloud = SceneCloud.from_points(np.zeros((3, 3)))
    with pytest.raises(PoseError):
        perceive(cloud, [0.0, 0.0], 0.0)
    with pytest.raises(PoseError):
        perceive(cloud, [0.0, np.nan, 0.0], 0.0)


@pytest.mark.parametrize(
    "root",
    [(0.1, 0.2, 0.9), (30.0, -40.0, 5.0), (-7.9, 5.9, -3.0), (0.0, 0.0, 100.0)],  # inside, far outside, corner
)
@pytest.mark.parametrize("cell", [None, 0.05, 3.0])
def test_knn_is_exact(root, cell):
    rng = np.random.default_rng(4)
    # uneven density: a dense patch, sparse clutter, an isolated far cluster
    pts = np.concatenate([
        rng.uniform([-8, -6, 0], [8, 6, 2.5], size=(6000, 3)),
        rng.normal([2, 1, 0.5], 0.2, size=(6000, 3)),
        rng.normal([20, 20, 0], 0.5, size=(50, 3)),
    ]).astype(np.float32)
    cfg = PerceptionConfig(voxel_size=0.0, index_cell_size=cell, K2=3000)
    cloud = SceneCloud.from_points(pts, cfg)
    for k in (1, 2500, 3000, len(pts) + 10):
        nb = cloud.knn(root, k)
        d = np.sqrt(((pts.astype(np.float64) - root) ** 2).sum(axis=1))
        d.sort()
        got = np.sort(np.sqrt(nb.d2.astype(np.float64)))
        assert got.shape[0] == min(k, len(pts))
        np.testing.assert_allclose(got, d[: got.shape[0]], rtol=1e-5, atol=1e-5)
        if k <= len(pts):
            assert nb.radius == pytest.approx(d[k - 1], rel=1e-5)
        else:
            assert nb.radius == math.inf


def test_shipped_yaml_holds_the_paper_values():
    cfg = load_section(PerceptionConfig, "perception", paths=shipped_config_files())
    assert cfg == PerceptionConfig()  # yaml and dataclass defaults agree
    assert (cfg.K1, cfg.L1, cfg.L2, cfg.K2, cfg.S, cfg.M, cfg.C0) == (2500, 36, 18, 20000, 8.2, 41, 0.8)
    assert cfg.cell == pytest.approx(0.2) and cfg.L3 == 43


def test_config_rejects_bad_values(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("perception:\n  K1: 0\n")
    with pytest.raises(ConfigError, match="K1"):
        load_section(PerceptionConfig, "perception", paths=[f])
    f.write_text("perception:\n  voxel_sise: 0.1\n")
    with pytest.raises(ConfigError, match="unknown"):
        load_section(PerceptionConfig, "perception", paths=[f])
    with pytest.raises(ConfigError, match="voxel_size"):
        PerceptionConfig.from_config(voxel_size=-1.0)
