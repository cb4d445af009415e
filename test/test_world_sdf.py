"""SDF grids: sign convention, accuracy, PROX file layout and loader."""
import json

import numpy as np
import pytest

from demos_ros.core.world.config import SDFConfig
from demos_ros.core.world.geometry import box_sdf, scene_sdf_analytic
from demos_ros.core.world.layout import generate_room
from demos_ros.core.world.scene import Primitive, Scene, SceneObject
from demos_ros.core.world.sdf import SDFFormatError, SDFGrid, build_sdf, signed_distance_primitives


def _box_scene(*prims) -> Scene:
    objs = tuple(SceneObject(i, "table", p.center, 0.0, p.size, (p,)) for i, p in enumerate(prims))
    return Scene("boxes", "room", 0, (-1.5, -1.5, 1.5, 1.5), 1.5, objs)


BOX = Primitive("box", (0.1, -0.2, 0.5), (0.8, 0.6, 1.0), 0.3)


def test_negative_inside_positive_outside_and_accurate():
    scene = _box_scene(BOX)
    grid = build_sdf(scene, SDFConfig(dim=64, margin=0.2, max_height=1.5))
    assert grid.distance(np.array([BOX.center]))[0] < -0.25          # deep inside: about -0.3
    assert grid.distance(np.array([[1.2, 1.2, 0.5]]))[0] > 0.5
    rng = np.random.default_rng(0)
    p = rng.uniform(grid.grid_min + 0.05, grid.grid_max - 0.05, size=(20000, 3))
    ref = box_sdf(p, BOX.center, BOX.size, BOX.yaw)
    d = grid.distance(p)
    assert np.all(np.sign(d[np.abs(ref) > 0.06]) == np.sign(ref[np.abs(ref) > 0.06]))
    err = np.abs(d - ref)
    spacing = grid.spacing.max()
    print(f"box SDF: spacing {spacing:.3f} m, |err| p50 {np.median(err):.4f} p99 {np.percentile(err, 99):.4f} max {err.max():.4f}")
    assert np.percentile(err, 99) < 0.5 * spacing
    assert err.max() < spacing
    # grid nodes are exact distances
    nodes = grid.node_points().reshape(-1, 3)
    assert np.abs(grid.values.reshape(-1) - box_sdf(nodes, BOX.center, BOX.size, BOX.yaw)).max() < 1e-4


def test_overlapping_primitives_keep_the_right_sign():
    a = Primitive("box", (0.0, 0.0, 0.5), (1.0, 1.0, 1.0))
    b = Primitive("box", (0.3, 0.0, 0.5), (1.0, 0.6, 0.6))          # overlaps a (parity would flip)
    c = Primitive("cylinder", (-0.4, 0.4, 0.5), (0.4, 0.4, 1.2))
    pts = np.array([[0.2, 0.0, 0.5], [0.45, 0.0, 0.5], [-0.4, 0.4, 0.5], [0.75, 0.0, 0.5], [2.0, 0.0, 0.5]])
    d = signed_distance_primitives([a, b, c], pts)
    assert d[0] < 0 and d[1] < 0 and d[2] < 0, "points inside overlapping solids are inside"
    assert d[3] < 0 and d[4] > 0
    ref = scene_sdf_analytic(_box_scene(a, b), pts[[0, 1, 3, 4]])
    assert np.allclose(d[[0, 1, 3, 4]], ref, atol=1e-4)


def test_room_sdf_matches_analytic_union():
    scene = generate_room(1)
    grid = build_sdf(scene, SDFConfig(dim=48))
    nodes = grid.node_points().reshape(-1, 3)
    ref = scene_sdf_analytic(scene, nodes)
    # cylinders are 20-gons in the mesh: allow the polygon's inset
    assert np.abs(grid.values.reshape(-1) - ref).max() < 0.01
    assert np.mean(np.sign(grid.values.reshape(-1)) == np.sign(ref)) > 0.999


def test_prox_files_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    g = SDFGrid(rng.normal(size=(7, 7, 7)).astype(np.float32), [-1.0, -2.0, 0.0], [3.0, 1.5, 2.5])
    npy, js = g.save(tmp_path, "MPH1Library")
    assert npy.name == "MPH1Library_sdf.npy" and js.name == "MPH1Library.json"
    meta = json.loads(js.read_text())
    assert set(meta) == {"min", "max", "dim"} and meta["dim"] == 7
    back = SDFGrid.from_files(npy, js)
    assert np.array_equal(back.values, g.values)
    assert np.array_equal(back.grid_min, g.grid_min) and np.array_equal(back.grid_max, g.grid_max)
    # PROX scripts may store the grid flat; POSA json files carry extra keys
    np.save(npy, g.values.reshape(-1))
    js.write_text(json.dumps({**meta, "badding_val": 0.0, "bbox": [[0, 0, 0], [1, 1, 1]]}))
    assert np.array_equal(SDFGrid.from_dir(tmp_path, "MPH1Library").values, g.values)


def test_loader_errors_name_the_problem(tmp_path):
    g = SDFGrid(np.zeros((4, 4, 4), np.float32), [0, 0, 0], [1, 1, 1])
    npy, js = g.save(tmp_path, "s")
    js.write_text(json.dumps({"min": [0, 0, 0], "max": [1, 1, 1], "dim": 5}))
    with pytest.raises(SDFFormatError, match="dim=5"):
        SDFGrid.from_files(npy, js)
    js.write_text(json.dumps({"min": [0, 0, 0], "dim": 4}))
    with pytest.raises(SDFFormatError, match="'max'"):
        SDFGrid.from_files(npy, js)
    with pytest.raises(SDFFormatError, match="does not exist"):
        SDFGrid.from_files(tmp_path / "nope_sdf.npy", js)


def test_index_order_matches_prox_grid_sample():
    """values[i, j, k] is at min + (i, j, k) * spacing (x first), as PROX's
    grid_sample(sdf.view(1,1,D,D,D), norm[..., [2, 1, 0]], align_corners=True) reads it."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    lo, hi, dim = np.array([-1.0, 0.5, -0.2]), np.array([2.0, 2.0, 1.8]), 9
    axes = [np.linspace(lo[a], hi[a], dim) for a in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    f = lambda x, y, z: 1.0 * x - 2.0 * y + 3.0 * z + 0.5           # noqa: E731, trilinear is exact for it
    g = SDFGrid(f(X, Y, Z).astype(np.float32), lo, hi)
    rng = np.random.default_rng(2)
    p = rng.uniform(lo, hi, size=(500, 3))
    d, grad = g.distance(p, return_gradient=True)
    assert np.allclose(d, f(p[:, 0], p[:, 1], p[:, 2]), atol=1e-5)
    assert np.allclose(grad, [1.0, -2.0, 3.0], atol=1e-4)
    # the query PROX uses in its penetration loss
    sdf = torch.tensor(g.values).view(1, 1, dim, dim, dim)
    norm = torch.tensor((p - lo) / (hi - lo) * 2 - 1, dtype=torch.float32)
    ref = torch.nn.functional.grid_sample(sdf, norm[:, [2, 1, 0]].view(1, -1, 1, 1, 3),
                                          padding_mode="border", align_corners=True).view(-1).numpy()
    assert np.allclose(d, ref, atol=1e-4)


def test_gradient_matches_finite_differences_and_border_clamp():
    scene = _box_scene(BOX)
    grid = build_sdf(scene, SDFConfig(dim=40, margin=0.2, max_height=1.5))
    rng = np.random.default_rng(3)
    p = rng.uniform(grid.grid_min + 0.1, grid.grid_max - 0.1, size=(200, 3))
    _, g = grid.distance(p, return_gradient=True)
    h = 1e-4
    fd = np.stack([(grid.distance(p + h * e) - grid.distance(p - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    frac = ((p - grid.grid_min) / grid.spacing) % 1.0
    away = np.all((frac > 0.01) & (frac < 0.99), axis=1)             # gradient jumps across cell faces
    assert away.sum() > 150
    assert np.allclose(g[away], fd[away], atol=2e-3)
    outside = grid.grid_max + np.array([[1.0, 0.0, 0.0]])
    assert np.allclose(grid.distance(outside), grid.distance(grid.grid_max[None]))


def test_exported_scene_folder_reads_back(tmp_path):
    from demos_ros.core.world.config import ScanConfig, WorldConfig
    from demos_ros.core.world.export import export_scene, load_exported

    cfg = WorldConfig(sdf=SDFConfig(dim=32), scan=ScanConfig(density=50.0))
    scene = generate_room(6)
    out = export_scene(scene, tmp_path, cfg)
    back = load_exported(tmp_path, scene.scene_id)
    assert back.scene == scene
    assert np.array_equal(back.sdf.values, out.sdf.values) and np.array_equal(back.cloud, out.cloud)
    assert (tmp_path / "sdf" / f"{scene.scene_id}_sdf.npy").is_file()
    # the mesh file is a valid PLY that open3d reads with all triangles
    import open3d as o3d

    m = o3d.io.read_triangle_mesh(str(out.paths["mesh"]))
    assert len(m.triangles) == sum(12 if p.shape == "box" else 80 for p in scene.primitives())
    # the scan lies on the surface: SDF near zero at cloud points (noise 5 mm, grid interpolation)
    d = back.sdf.distance(back.cloud[back.cloud[:, 2] < back.sdf.grid_max[2]])
    assert np.median(np.abs(d)) < 0.03


def test_grid_agrees_with_the_state_annotators_prox_reader():
    """The annotator's independent PROX-layout reader sees the same distances."""
    states = pytest.importorskip("demos_ros.core.states.scene_distance")
    grid = build_sdf(_box_scene(BOX), SDFConfig(dim=40, margin=0.2, max_height=1.5))
    reader = states.grid_sdf_distance(grid.values, grid.grid_min, grid.grid_max)
    p = np.random.default_rng(5).uniform(grid.grid_min, grid.grid_max, size=(2000, 3))
    assert np.allclose(reader(p), grid.distance(p), atol=1e-5)
