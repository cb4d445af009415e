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
    voxel_downsample,
    voxel_downsample_indices,
)
from demos_ros.core.perception.cloud import nests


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


def voxels_kept(pts, v, dense_max_cells=8_000_000):
    x, y, z = (np.ascontiguousarray(pts[:, i], dtype=np.float32) for i in range(3))
    return voxel_downsample_indices(x, y, z, v, dense_max_cells)


@pytest.mark.parametrize("dense_max_cells", [8_000_000, 1])
def test_voxel_of_a_point_depends_on_that_point_alone(dense_max_cells):
    # floor(y * float32(20)): -0.62 -> -13, 0.59999996 -> 11, 0.6 -> 12: three voxels,
    # with or without the far point that moves the bounding box.
    y = np.array([-0.62, 0.59999996, 0.6], np.float32)
    pts = np.stack([np.zeros(3), y, np.zeros(3)], axis=1).astype(np.float32)
    assert len(set(voxel_keys_reference(pts, 0.05))) == 3
    assert len(voxels_kept(pts, 0.05, dense_max_cells)) == 3
    assert len(voxels_kept(pts[1:], 0.05, dense_max_cells)) == 2  # 11 and 12


@pytest.mark.parametrize("scale, v", [(3e8, 0.1), (1e12, 0.1), (1e19, 1.0), (1e30, 0.5), (3e38, 1.0)])
def test_voxel_keys_are_exact_for_far_points(scale, v):
    rng = np.random.default_rng(2)
    pts = np.concatenate([
        rng.uniform(-1, 1, size=(200, 3)),  # near the origin
        rng.uniform(-1, 1, size=(200, 3)) * scale,  # far out, in every direction
        np.array([[scale, 0, 0], [2 * scale if scale < 1e38 else -scale, 0, 0]]),
    ]).astype(np.float32)
    idx = voxels_kept(pts, v)
    keys_all = voxel_keys_reference(pts, v)
    kept = [keys_all[i] for i in idx]
    assert len(set(kept)) == len(kept)  # one point per voxel: no two far voxels merged
    assert set(kept) == set(keys_all)  # every occupied voxel represented


def test_voxel_keys_beyond_int32_do_not_merge():
    # 3e8 m and 6e8 m at 0.1 m voxels are keys 3e9 and 6e9, both beyond int32
    pts = np.array([[0, 0, 0], [3e8, 0, 0], [6e8, 0, 0]], np.float32)
    assert sorted(voxels_kept(pts, 0.1).tolist()) == [0, 1, 2]
    assert sorted(voxels_kept(pts, 0.1, dense_max_cells=1).tolist()) == [0, 1, 2]


def test_voxel_downsampling_rejects_undefined_voxels():
    pts = np.array([[0, 0, 0], [1e38, 0, 0]], np.float32)  # 1e38 / 0.05 overflows float32
    with pytest.raises(CloudError, match="float32"):
        voxels_kept(pts, 0.05)
    with pytest.raises(CloudError, match="finite"):
        voxels_kept(np.array([[0, np.nan, 0]], np.float32), 0.05)
    with pytest.raises(CloudError, match="voxel_size"):
        voxels_kept(pts, -0.1)


def clumped_cloud(seed, n=6000):
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.uniform([-3, -2, -0.5], [4, 2, 2.5], size=(n // 2, 3)),
                           rng.normal([1, 1, 1], 0.08, size=(n // 2, 3))]).astype(np.float32)


@pytest.mark.parametrize("dense_max_cells", [8_000_000, 1])  # dense grid and sort fallback
def test_each_voxel_keeps_its_last_point_in_input_order(dense_max_cells):
    pts = clumped_cloud(1)
    idx = voxels_kept(pts, 0.1, dense_max_cells)
    keys = voxel_keys_reference(pts, 0.1)
    last = {}
    for i, k in enumerate(keys):
        last[k] = i
    np.testing.assert_array_equal(idx, sorted(last.values()))    # the last point of every voxel, in input order


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("dense_max_cells", [8_000_000, 1])
def test_down_sampling_nests_across_power_of_two_voxels(seed, dense_max_cells):
    pts = clumped_cloud(seed)
    fine = voxel_downsample(pts, 0.05, dense_max_cells)
    for coarse in (0.1, 0.2):
        assert nests(0.05, coarse)
        np.testing.assert_array_equal(voxel_downsample(fine, coarse, dense_max_cells),
                                      voxel_downsample(pts, coarse, dense_max_cells))


def test_nests_only_for_power_of_two_multiples():
    assert nests(0.05, 0.1) and nests(0.05, 0.05) and nests(0.025, 0.1)
    assert not nests(0.05, 0.15) and not nests(0.1, 0.05) and not nests(0.0, 0.1) and not nests(0.05, 0.0)


def test_voxel_downsample_keeps_input_order_and_zero_keeps_all():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-2, 2, size=(3000, 3)).astype(np.float32)
    thin = voxel_downsample(pts, 0.5)
    idx = voxels_kept(pts, 0.5)
    assert np.all(np.diff(idx) > 0)                              # input order
    np.testing.assert_array_equal(thin, pts[idx])
    assert thin.dtype == np.float32 and thin.flags["C_CONTIGUOUS"] and len(thin) < len(pts)
    np.testing.assert_array_equal(voxel_downsample(pts.astype(np.float64), 0.0), pts)
    with pytest.raises(CloudError, match="shape"):
        voxel_downsample(pts[:, :2], 0.5)


@pytest.mark.parametrize("far", [1e38, 1e19, -2e5])
def test_scene_cloud_rejects_coordinates_beyond_max_coordinate(far):
    pts = np.zeros((2, 3), np.float32)
    pts[1, 0] = far
    with pytest.raises(CloudError, match="max_coordinate"):
        SceneCloud.from_points(pts, PerceptionConfig())
    with pytest.raises(CloudError, match="max_coordinate"):
        SceneCloud.from_points(pts, PerceptionConfig(voxel_size=0.0))
    wide = PerceptionConfig(max_coordinate=1e18, voxel_size=1.0)
    if abs(far) <= wide.max_coordinate:
        assert len(SceneCloud.from_points(pts, wide)) == 2
    pts[0, 1] = np.nan  # dropped, then the rest is checked
    with pytest.raises(CloudError, match="max_coordinate"):
        SceneCloud.from_points(pts, PerceptionConfig())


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
    with pytest.raises(PoseError, match="max_coordinate"):  # float32 distances would overflow
        perceive(cloud, [1e30, 0.0, 0.0], 0.0)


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
    with pytest.raises(ConfigError, match="max_coordinate"):
        PerceptionConfig.from_config(max_coordinate=1e30)


def test_config_rejects_K1_above_K2():
    with pytest.raises(ValueError, match=r"K1 \(3000\) must not exceed K2 \(1000\)"):
        PerceptionConfig(K1=3000, K2=1000)
    cfg = PerceptionConfig(K1=1000, K2=1000, voxel_size=0.0)  # equal is fine
    p = perceive(SceneCloud.from_points(np.random.default_rng(0).uniform(-2, 2, (3000, 3)), cfg), [0, 0, 0], 0.0)
    assert p.n1 == p.n2 == 1000
