"""SAP and BEP on analytic scenes whose maps are known in closed form."""
import math

import numpy as np
import pytest

from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive
from demos_ros.core.perception.bev import bin_centres
from demos_ros.core.perception.spherical import bin_centre_directions

H = 0.9  # root height above the floor


def floor_grid(half=6.0, step=0.05, z=0.0):
    t = np.arange(-half, half + 1e-9, step)
    gx, gy = np.meshgrid(t, t, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])


def lat_edges(cfg):
    return -90.0 + np.arange(cfg.L2 + 1) * (180.0 / cfg.L2)  # (L2+1,) degrees


# --------------------------------------------------------------------------- floor


@pytest.mark.parametrize("yaw", [0.0, 0.4, -2.0])
def test_flat_floor(yaw):
    cfg = PerceptionConfig(voxel_size=0.0)
    root = np.array([0.013, 0.021, H])
    p = perceive(SceneCloud.from_points(floor_grid(), cfg), root, yaw)
    assert p.n1 == cfg.K1 and p.n2 == cfg.K2

    # BEP: every bin well inside the K2 disc sees the floor at elevation C0 - H
    centres = bin_centres(root, yaw, cfg.S, cfg.M) - root[:2]  # (M, M, 2)
    hdist = np.linalg.norm(centres, axis=-1)  # (M, M)
    r2_h = math.sqrt(p.r2**2 - H**2)  # horizontal radius of the K2 neighbourhood
    inside = hdist < r2_h - cfg.cell
    outside = hdist > r2_h + cfg.cell
    assert inside.sum() > 0.5 * cfg.M**2
    assert p.bep_mask[inside].all()
    np.testing.assert_allclose(p.bep[inside], cfg.C0 - H, atol=1e-6)
    assert not p.bep_mask[outside].any()
    np.testing.assert_allclose(p.bep[outside], cfg.C0 - cfg.bep_empty_depth)

    # SAP: floor points in latitude bin [lo, hi) (below the horizon) lie at
    # distance H / sin|lat| between H/sin|lo| and H/sin|hi|; dense sampling
    # puts the minimum within a grid step of the steep edge.
    edges = np.radians(lat_edges(cfg))
    for j in range(cfg.L2):
        lo, hi = edges[j], edges[j + 1]
        if hi < 0 and H / math.sin(-hi) < p.r1:  # bin fully inside the K1 sphere
            d_min, d_max = H / math.sin(-lo), H / math.sin(-hi)
            col = p.sap[:, j]
            if j >= 1:  # the nadir row is too thin to hit every longitude
                assert p.sap_mask[:, j].all(), j
            seen = p.sap_mask[:, j]
            assert (col[seen] >= d_min - 1e-5).all() and (col[seen] <= d_max + 1e-5).all(), j
            # at the bin centre latitude, within a bin's tolerance
            centre = H / math.sin(-(lo + hi) / 2)
            assert np.abs(col[seen] - centre).max() <= (d_max - d_min), j
        if lo >= 0:  # above the horizon nothing is seen
            assert not p.sap_mask[:, j].any()
            np.testing.assert_array_equal(p.sap[:, j], np.float32(cfg.sap_empty_depth))
    # straight down: the nearest floor point is (almost) under the root
    assert p.sap[:, 0][p.sap_mask[:, 0]].min() == pytest.approx(H, abs=2e-3)


# --------------------------------------------------------------------------- wall


def wall(distance, bearing, root, half_width=3.0, height=2.5, step=0.02):
    """Vertical wall perpendicular to world bearing ``bearing`` at ``distance`` from root."""
    n = np.array([math.cos(bearing), math.sin(bearing), 0.0])  # wall normal (towards wall)
    t = np.array([-math.sin(bearing), math.cos(bearing), 0.0])  # along the wall
    s = np.arange(-half_width, half_width + 1e-9, step)
    zz = np.arange(0.0, height + 1e-9, step)
    gs, gz = np.meshgrid(s, zz, indexing="ij")
    foot = np.array([root[0], root[1], 0.0]) + distance * n
    return foot + gs.reshape(-1, 1) * t + gz.reshape(-1, 1) * [0, 0, 1]


@pytest.mark.parametrize("bearing,yaw", [(1.2, 0.3), (1.2, 2.0), (-2.6, 0.5), (0.05, -3.0)])
def test_wall_at_known_bearing(bearing, yaw):
    cfg = PerceptionConfig(voxel_size=0.0)
    root = np.array([0.5, -0.3, 1.0])  # z on a wall row: the foot of the perpendicular is a point
    dist = 1.5
    p = perceive(SceneCloud.from_points(wall(dist, bearing, root), cfg), root, yaw)
    rel = (bearing - yaw + math.pi) % (2 * math.pi) - math.pi  # body-relative bearing
    i_expected = math.floor((rel + math.pi) / (2 * math.pi / cfg.L1))
    i, j = np.unravel_index(np.argmin(p.sap), p.sap.shape)
    assert (i, j) == (i_expected, cfg.L2 // 2)  # latitude 0 belongs to the bin above the horizon
    assert p.sap[i, j] == pytest.approx(dist, abs=1e-5)
    # the bin centre direction of the minimum points at the wall
    direction = bin_centre_directions(yaw, cfg.L1, cfg.L2)[i, j]
    world_bearing = math.atan2(direction[1], direction[0])
    assert abs((world_bearing - bearing + math.pi) % (2 * math.pi) - math.pi) <= math.radians(5) + 1e-9
    # nothing is seen on the opposite side
    opposite = (i_expected + cfg.L1 // 2) % cfg.L1
    assert not p.sap_mask[opposite].any()


# --------------------------------------------------------------------------- box


def box_points(u0, u1, v0, v1, height, yaw, root, step=0.02):
    """Top and four sides of a box given in the body frame, returned in world."""
    us = np.arange(u0, u1 + 1e-9, step)
    vs = np.arange(v0, v1 + 1e-9, step)
    zs = np.arange(0.0, height + 1e-9, step)
    top = np.array([(u, v, height) for u in us for v in vs])
    sides = [(u, v, z) for z in zs for u in us for v in (v0, v1)] + [
        (u, v, z) for z in zs for v in vs for u in (u0, u1)
    ]
    body = np.concatenate([top, np.array(sides)])
    c, s = math.cos(yaw), math.sin(yaw)
    wx = root[0] + c * body[:, 0] - s * body[:, 1]
    wy = root[1] + s * body[:, 0] + c * body[:, 1]
    return np.column_stack([wx, wy, body[:, 2]])


@pytest.mark.parametrize("yaw", [0.0, 0.8, -2.3])
@pytest.mark.parametrize("voxel", [0.0, 0.07])
def test_box_in_front(yaw, voxel):
    cfg = PerceptionConfig(voxel_size=voxel)
    root = np.array([0.31, -0.17, H])
    u0, u1, v0, v1, hb = 1.0, 1.6, -0.25, 0.25, 0.45  # box ahead of the body
    floor = floor_grid(half=6.0, step=0.05)
    c, s = math.cos(yaw), math.sin(yaw)
    du, dv = floor[:, 0] - root[0], floor[:, 1] - root[1]
    u, v = c * du + s * dv, -s * du + c * dv
    floor = floor[~((u > u0) & (u < u1) & (v > v0) & (v < v1))]  # hidden under the box
    pts = np.concatenate([floor, box_points(u0, u1, v0, v1, hb, yaw, root)])
    p = perceive(SceneCloud.from_points(pts, cfg), root, yaw)

    cell, half = cfg.cell, cfg.S / 2
    lo_a = -half + np.arange(cfg.M) * cell  # (M,) lower edge of bin a along forward
    hits_u = (lo_a + cell > u0) & (lo_a <= u1)  # bins the box footprint touches
    hits_v = (lo_a + cell > v0) & (lo_a <= v1)
    box_cells = hits_u[:, None] & hits_v[None, :]
    assert box_cells.sum() == 4 * 3  # a in 25..28, b in 19..21
    # a voxel keeps one of its points, so the top of a box may read up to one voxel lower
    top = cfg.C0 - (H - hb)
    assert (p.bep[box_cells] <= top + 1e-5).all() and (p.bep[box_cells] >= top - voxel - 1e-5).all()
    if voxel == 0.0:
        np.testing.assert_allclose(p.bep[box_cells], top, atol=1e-5)
    # floor cells more than one cell away from the box, inside the covered area
    near_u = (lo_a + 2 * cell > u0) & (lo_a - cell <= u1)
    near_v = (lo_a + 2 * cell > v0) & (lo_a - cell <= v1)
    centres = np.linalg.norm(bin_centres(root, yaw, cfg.S, cfg.M) - root[:2], axis=-1)
    floor_cells = ~(near_u[:, None] & near_v[None, :]) & (centres < 3.0)
    assert p.bep_mask[floor_cells].all()
    np.testing.assert_allclose(p.bep[floor_cells], cfg.C0 - H, atol=1e-5)
    # forward is the first axis: the box is ahead (a > M//2), centred left/right
    a, b = np.nonzero(box_cells)
    assert a.min() > cfg.M // 2 and b.min() < cfg.M // 2 < b.max()


def test_box_world_aligned():
    cfg = PerceptionConfig(voxel_size=0.0, heading_aligned_bev=False)
    root = np.array([0.31, -0.17, H])
    # box at world +y (to the left in world), body yawed: map must not turn
    pts = np.concatenate([floor_grid(), box_points(1.0, 1.6, -0.25, 0.25, 0.45, math.pi / 2, root)])
    p = perceive(SceneCloud.from_points(pts, cfg), root, yaw=2.9)
    a = (np.arange(cfg.M) + 0.5) * cfg.cell - cfg.S / 2
    inside = (np.abs(a)[:, None] < 0.2) & ((a > 1.1) & (a < 1.5))[None, :]  # x ~ 0, y in box
    assert inside.sum() > 0
    np.testing.assert_allclose(p.bep[inside], cfg.C0 - (H - 0.45), atol=1e-5)


# --------------------------------------------------------------------------- above the camera


def test_ceiling_and_overhang_do_not_blind_the_map():
    cfg = PerceptionConfig(voxel_size=0.0)
    root = np.array([0.02, 0.03, H])
    ceiling = floor_grid(half=6.0, step=0.05, z=2.5)
    lamp = floor_grid(half=0.3, step=0.02, z=H + 0.5) + [2.0, 0.0, 0.0]  # within head clearance
    pts = np.concatenate([floor_grid(), ceiling, lamp])
    p = perceive(SceneCloud.from_points(pts, cfg), root, 0.0)
    a = (np.arange(cfg.M) + 0.5) * cfg.cell - cfg.S / 2
    under_lamp = (np.abs(a - 2.0)[:, None] < 0.2) & (np.abs(a)[None, :] < 0.2)
    # the lamp is an obstacle at head height: elevation C0 (D = 0)
    np.testing.assert_allclose(p.bep[under_lamp], cfg.C0, atol=1e-6)
    others = p.bep_mask & ~((np.abs(a - 2.0)[:, None] < 0.5) & (np.abs(a)[None, :] < 0.5))
    assert others.sum() > 20
    np.testing.assert_allclose(p.bep[others], cfg.C0 - H, atol=1e-6)  # ceiling ignored
    # clearance 0 ignores every point above the camera plane
    cfg0 = PerceptionConfig(voxel_size=0.0, bev_clearance=0.0)
    p0 = perceive(SceneCloud.from_points(pts, cfg0), root, 0.0)
    np.testing.assert_allclose(p0.bep[under_lamp & p0.bep_mask], cfg.C0 - H, atol=1e-6)


# --------------------------------------------------------------------------- degenerate clouds


@pytest.mark.parametrize("pts", [np.zeros((0, 3)), np.full((4, 3), np.nan)])
def test_empty_scene(pts):
    cfg = PerceptionConfig()
    cloud = SceneCloud.from_points(pts, cfg)
    assert len(cloud) == 0
    p = perceive(cloud, [0.0, 0.0, 0.9], 0.5)
    assert p.sap.shape == (cfg.L1, cfg.L2) and p.bep.shape == (cfg.M, cfg.M)
    assert p.sap.dtype == np.float32 and p.bep.dtype == np.float32
    assert not p.sap_mask.any() and not p.bep_mask.any()
    np.testing.assert_array_equal(p.sap, np.float32(cfg.sap_empty_depth))
    np.testing.assert_array_equal(p.bep, np.float32(cfg.C0 - cfg.bep_empty_depth))
    assert p.r1 == math.inf and p.r2 == math.inf and p.n1 == 0 and p.n2 == 0


def test_fewer_points_than_k_uses_all():
    cfg = PerceptionConfig(voxel_size=0.0)
    pts = np.array([[1.0, 0.0, 0.9], [0.0, 2.0, 0.9], [0.0, 0.0, 0.0]])
    p = perceive(SceneCloud.from_points(pts, cfg), [0.0, 0.0, 0.9], 0.0)
    assert p.n1 == 3 and p.n2 == 3 and p.r1 == math.inf
    assert p.sap_mask.sum() == 3
    assert sorted(p.sap[p.sap_mask].tolist()) == pytest.approx([0.9, 1.0, 2.0])
    assert p.bep_mask.sum() == 3


# --------------------------------------------------------------------------- edges and poles


def sap_bins_of(points, yaw, cfg, root=(0.0, 0.0, 0.0)):
    """(i, j) of every seen SAP bin for single-point clouds."""
    out = []
    for q in points:
        p = perceive(SceneCloud.from_points(np.array([q]), cfg), root, yaw)
        (i,), (j,) = np.nonzero(p.sap_mask)
        out.append((int(i), int(j)))
    return out


def test_sap_edges_and_poles():
    cfg = PerceptionConfig(voxel_size=0.0)  # 10 deg bins
    # heading +x: forward (0 deg) is the lower edge of bin 18, left (+90) of bin 27,
    # behind (+-180) of bin 0, right (-90) of bin 9; latitude 0 is the lower edge of bin 9
    pts = [(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (0, 0, 0)]
    expected = [(18, 9), (27, 9), (0, 9), (9, 9), (18, 17), (18, 0), (18, 9)]
    assert sap_bins_of(pts, 0.0, cfg) == expected
    # heading +y (cos(pi/2) is not exactly 0): the same body directions, rotated
    pts_rot = [(0, 1, 0), (-1, 0, 0), (0, -1, 0), (1, 0, 0), (0, 0, 2), (0, 0, -2)]
    assert sap_bins_of(pts_rot, math.pi / 2, cfg) == expected[:6]
    assert sap_bins_of(pts_rot, math.pi / 2 + 2 * math.pi, cfg) == expected[:6]


def test_sap_edges_coarse_bins():
    cfg = PerceptionConfig(voxel_size=0.0, L1=8, L2=4)  # 45 deg bins
    pts = [(1, 1, 0), (-1, 1, 0), (-1, -1, 0), (1, 0, 1), (1, 0, -1), (1, -1, 0)]
    # 45 deg -> lower edge of bin 5; 135 -> bin 7; -135 -> bin 1; lat +45 -> bin 3, -45 -> bin 1
    assert sap_bins_of(pts, 0.0, cfg) == [(5, 2), (7, 2), (1, 2), (4, 3), (4, 1), (3, 2)]


def test_bev_edges_padding_and_camera_plane():
    cfg = PerceptionConfig(voxel_size=0.0, S=8.0, M=8, bev_clearance=0.5)  # 1 m bins, edges at integers
    root = (0.0, 0.0, 1.0)

    def cells(points):
        p = perceive(SceneCloud.from_points(np.array(points, float), cfg), root, 0.0)
        return {(int(a), int(b)): float(p.bep[a, b]) for a, b in zip(*np.nonzero(p.bep_mask))}

    # on an edge -> the bin above; -S/2 is inside (bin 0), +S/2 is padding (discarded)
    assert cells([(1.0, 0.0, 0.0)]) == {(5, 4): pytest.approx(cfg.C0 - 1.0)}
    assert cells([(-4.0, -4.0, 0.0)]) == {(0, 0): pytest.approx(cfg.C0 - 1.0)}
    assert cells([(4.0, 0.0, 0.0)]) == {}
    assert cells([(0.5, 4.0, 0.0)]) == {}
    assert cells([(9.0, 9.0, 0.0)]) == {}
    # camera plane at root z: a point on it has D = 0; one at the clearance too; above is ignored
    assert cells([(0.5, 0.5, 1.0)]) == {(4, 4): pytest.approx(cfg.C0)}
    assert cells([(0.5, 0.5, 1.5)]) == {(4, 4): pytest.approx(cfg.C0)}
    assert cells([(0.5, 0.5, 1.51)]) == {}
    # heading-aligned: at yaw pi/2 body forward is world +y
    p = perceive(SceneCloud.from_points(np.array([[0.0, 1.0, 0.0]]), cfg), root, math.pi / 2)
    assert list(zip(*np.nonzero(p.bep_mask))) == [(5, 4)]


def test_sap_edges_after_heading_rotation():
    """Headings at multiples of 10 deg put world-axis points exactly on longitude edges."""
    cfg = PerceptionConfig(voxel_size=0.0)
    axes = {0: (1, 0, 0), 90: (0, 1, 0), 180: (-1, 0, 0), -90: (0, -1, 0)}
    for k in range(-36, 37, 1):
        got = sap_bins_of(list(axes.values()), math.radians(10 * k), cfg)
        # exact arithmetic: relative longitude (deg) = world - 10 k, an edge; bin above it
        want = [(((w - 10 * k + 180) // 10) % cfg.L1, cfg.L2 // 2) for w in axes]
        assert got == want, k


@pytest.mark.parametrize("heading_aligned", [True, False])
def test_bin_centre_helpers_match_the_maps(heading_aligned):
    """The helpers the RViz node draws with put every seen bin where its point is."""
    cfg = PerceptionConfig(voxel_size=0.0, heading_aligned_bev=heading_aligned)
    rng = np.random.default_rng(7)
    root = np.array([0.4, -1.2, 0.9])
    for _ in range(20):
        q = root + rng.uniform([-4, -4, -1.5], [4, 4, 0.5])
        yaw = float(rng.uniform(-4, 4))
        p = perceive(SceneCloud.from_points(q[None], cfg), root, yaw)
        (a,), (b,) = np.nonzero(p.bep_mask) if p.bep_mask.any() else ((None,), (None,))
        if a is not None:
            centre = bin_centres(root, yaw, cfg.S, cfg.M, heading_aligned)[a, b]
            e = q[:2] - centre
            psi = yaw if heading_aligned else 0.0
            e_body = (math.cos(psi) * e[0] + math.sin(psi) * e[1], -math.sin(psi) * e[0] + math.cos(psi) * e[1])
            assert np.abs(e_body).max() <= cfg.cell / 2 + 1e-9  # inside the (rotated) square cell
        (i,), (j,) = np.nonzero(p.sap_mask)
        d = bin_centre_directions(yaw, cfg.L1, cfg.L2)[i, j]
        u = (q - root) / np.linalg.norm(q - root)
        lon_err = math.atan2(d[0] * u[1] - d[1] * u[0], d[0] * u[0] + d[1] * u[1])  # azimuth difference
        assert abs(lon_err) <= math.radians(5) + 1e-9
        assert abs(math.asin(d[2]) - math.asin(u[2])) <= math.radians(5) + 1e-9
