"""PBLSP equals a slow, obviously-correct float64 reference with explicit loops.

The reference re-derives every convention from the documentation in
spherical.py / bev.py with scalar ``math`` calls, one point at a time, and a
full sort for the nearest points.  The fast path must give the same maps.
"""
import math

import numpy as np
import pytest

from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive, perceive_batch

EPS = 1e-9  # documented on-edge tolerance (fraction of a bin)


def reference_perceive(points, root, yaw, cfg):
    """Loop implementation: returns sap, sap_mask, bep, bep_mask, r1, r2."""
    pts = [tuple(float(c) for c in p) for p in points]
    rx, ry, rz = (float(c) for c in root)
    dist = []
    for idx, (x, y, z) in enumerate(pts):
        dist.append((math.sqrt((x - rx) ** 2 + (y - ry) ** 2 + (z - rz) ** 2), idx))
    dist.sort()
    near1 = dist[: cfg.K1]
    near2 = dist[: cfg.K2]
    r1 = near1[-1][0] if len(pts) >= cfg.K1 else math.inf
    r2 = near2[-1][0] if len(pts) >= cfg.K2 else math.inf

    sap = [[math.inf] * cfg.L2 for _ in range(cfg.L1)]
    for dd, idx in near1:
        x, y, z = pts[idx]
        dx, dy, dz = x - rx, y - ry, z - rz
        h = math.hypot(dx, dy)
        if h == 0.0:
            lon = 0.0
        else:
            lon = math.atan2(dy, dx) - yaw  # world azimuth minus heading
            while lon < -math.pi:
                lon += 2 * math.pi
            while lon >= math.pi:
                lon -= 2 * math.pi
        lat = math.atan2(dz, h)
        width_lon = 2 * math.pi / cfg.L1
        width_lat = math.pi / cfg.L2
        i = math.floor((lon + math.pi) / width_lon + EPS) % cfg.L1
        j = min(math.floor((lat + math.pi / 2) / width_lat + EPS), cfg.L2 - 1)
        sap[i][j] = min(sap[i][j], dd)

    M = cfg.M
    cell = cfg.S / M
    bep = [[math.inf] * M for _ in range(M)]
    cam = rz + cfg.bev_camera_offset
    for _, idx in near2:
        x, y, z = pts[idx]
        dx, dy = x - rx, y - ry
        if cfg.heading_aligned_bev:
            u = math.cos(yaw) * dx + math.sin(yaw) * dy
            v = -math.sin(yaw) * dx + math.cos(yaw) * dy
        else:
            u, v = dx, dy
        a = math.floor((u + cfg.S / 2) / cell + EPS)
        b = math.floor((v + cfg.S / 2) / cell + EPS)
        if not (0 <= a < M and 0 <= b < M):
            continue  # padding ring, discarded
        if z > cam + cfg.bev_clearance:
            continue  # above head clearance: ignored
        D = max(cam - z, 0.0)
        bep[a][b] = min(bep[a][b], D)

    sap = np.array(sap)
    sap_mask = np.isfinite(sap)
    sap[~sap_mask] = cfg.sap_empty_depth
    D = np.array(bep)
    bep_mask = np.isfinite(D)
    D[~bep_mask] = cfg.bep_empty_depth
    return sap, sap_mask, cfg.C0 - D, bep_mask, r1, r2


def random_cloud(n, seed, root):
    rng = np.random.default_rng(seed)
    # a mix: uniform clutter, a floor patch and a dense cluster near the root
    a = rng.uniform([-6, -6, -1.5], [6, 6, 2.8], size=(n // 2, 3))
    b = np.column_stack([rng.uniform(-5, 5, n // 4), rng.uniform(-5, 5, n // 4), np.zeros(n // 4)])
    c = rng.normal(0, 0.6, size=(n - n // 2 - n // 4, 3))
    pts = np.concatenate([a, b, c]) + np.asarray(root) * [1, 1, 0]
    return pts.astype(np.float32)


def assert_same(p, ref):
    sap, sap_mask, bep, bep_mask, r1, r2 = ref
    np.testing.assert_array_equal(p.sap_mask, sap_mask)
    np.testing.assert_allclose(p.sap, sap, rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(p.bep_mask, bep_mask)
    np.testing.assert_allclose(p.bep, bep, rtol=1e-6, atol=1e-6)
    # radii: float32 selection distances vs float64 reference
    assert p.r1 == pytest.approx(r1, rel=1e-5) if math.isfinite(r1) else p.r1 == math.inf
    assert p.r2 == pytest.approx(r2, rel=1e-5) if math.isfinite(r2) else p.r2 == math.inf


SMALL = dict(K1=300, K2=3000, voxel_size=0.0)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi, 4.0])
def test_matches_reference_small_k(yaw):
    cfg = PerceptionConfig(**SMALL)
    root = (0.37, -0.81, 0.93)
    pts = random_cloud(9000, seed=int(abs(yaw) * 10), root=root)
    p = perceive(SceneCloud.from_points(pts, cfg), root, yaw)
    assert p.sap_mask.any() and p.bep_mask.any()
    assert_same(p, reference_perceive(pts, root, yaw, cfg))


@pytest.mark.parametrize("heading_aligned", [True, False])
def test_matches_reference_paper_k(heading_aligned):
    cfg = PerceptionConfig(voxel_size=0.0, heading_aligned_bev=heading_aligned)
    root = (1.3, 0.4, 0.88)
    yaw = 1.1
    pts = random_cloud(26000, seed=11, root=root)
    p = perceive(SceneCloud.from_points(pts, cfg), root, yaw)
    assert p.n1 == 2500 and p.n2 == 20000
    assert_same(p, reference_perceive(pts, root, yaw, cfg))


def test_matches_reference_on_downsampled_cloud():
    """With voxel down-sampling on, perception equals the reference on the kept points."""
    cfg = PerceptionConfig(K1=400, K2=4000, voxel_size=0.1, bev_camera_offset=0.2, bev_clearance=0.5)
    root = (-0.2, 0.3, 0.7)
    pts = random_cloud(30000, seed=5, root=root)
    cloud = SceneCloud.from_points(pts, cfg)
    assert len(cloud) < 30000
    p = perceive(cloud, root, -0.4)
    assert_same(p, reference_perceive(cloud.points, root, -0.4, cfg))


def test_fewer_points_than_k_matches_reference():
    cfg = PerceptionConfig(voxel_size=0.0)
    root = (0.0, 0.0, 0.9)
    pts = random_cloud(700, seed=3, root=root)
    p = perceive(SceneCloud.from_points(pts, cfg), root, 0.3)
    assert p.n1 == 700 and p.n2 == 700
    assert p.r1 == math.inf and p.r2 == math.inf
    assert_same(p, reference_perceive(pts, root, 0.3, cfg))


def test_batch_equals_single_poses():
    cfg = PerceptionConfig(**SMALL)
    pts = random_cloud(9000, seed=8, root=(0, 0, 0))
    cloud = SceneCloud.from_points(pts, cfg)
    rng = np.random.default_rng(2)
    roots = rng.uniform([-3, -3, 0.3], [3, 3, 1.2], size=(5, 3))
    yaws = rng.uniform(-math.pi, math.pi, 5)
    batch = perceive_batch(cloud, roots, yaws)
    assert batch.sap.shape == (5, cfg.L1, cfg.L2) and batch.bep.shape == (5, cfg.M, cfg.M)
    for b in range(5):
        one = perceive(cloud, roots[b], yaws[b])
        np.testing.assert_array_equal(batch.sap[b], one.sap)
        np.testing.assert_array_equal(batch.bep[b], one.bep)
        np.testing.assert_array_equal(batch.sap_mask[b], one.sap_mask)
        np.testing.assert_array_equal(batch.bep_mask[b], one.bep_mask)
        assert batch.r1[b] == one.r1 and batch.r2[b] == one.r2
