"""Scan-like point clouds: density, noise, hidden faces, single-view occlusion."""
import numpy as np

from demos_ros.core.world.config import ScanConfig
from demos_ros.core.world.geometry import box_sdf, scene_sdf_analytic
from demos_ros.core.world.layout import generate_room
from demos_ros.core.world.scan import sample_scan, scan_points
from demos_ros.core.world.scene import Primitive, Scene, SceneObject

FLOOR = Primitive("box", (0.0, 0.0, -0.05), (6.0, 6.0, 0.1))
CUBE = Primitive("box", (0.0, 0.0, 0.5), (1.0, 1.0, 1.0))


def _scene(*prims, sensor=(-2.5, 0.0, 0.5)) -> Scene:
    kinds = ["floor"] + ["table"] * (len(prims) - 1)
    objs = tuple(SceneObject(i, k, p.center, 0.0, p.size, (p,)) for i, (k, p) in enumerate(zip(kinds, prims)))
    return Scene("scan_test", "room", 0, (-3, -3, 3, 3), 1.5, objs, (), sensor)


def test_float32_and_density_matches_exposed_area():
    scene = _scene(FLOOR, CUBE)
    cfg = ScanConfig(density=300.0, noise=0.0)
    pts = scan_points(scene, cfg, seed=1)
    assert pts.dtype == np.float32 and pts.ndim == 2 and pts.shape[1] == 3
    # exposed: floor top minus the cube's foot (36 - 1) + cube sides and top (5); slab sides are below ground
    exposed = 35.0 + 5.0
    expected = exposed * cfg.density
    assert abs(len(pts) - expected) < 5 * np.sqrt(expected) + 0.01 * expected
    on_cube_top = np.abs(pts[:, 2] - 1.0) < 1e-6
    assert abs(on_cube_top.sum() - cfg.density) < 5 * np.sqrt(cfg.density)


def test_hidden_faces_are_not_scanned():
    scene = _scene(FLOOR, CUBE)
    pts = scan_points(scene, ScanConfig(density=400.0, noise=0.0))
    under_cube = (np.abs(pts[:, 0]) < 0.49) & (np.abs(pts[:, 1]) < 0.49) & (pts[:, 2] < 0.01)
    assert not under_cube.any(), "no points on the floor under the cube nor on its bottom face"
    assert (pts[:, 2] >= -0.01).all()


def test_noise_has_the_configured_std():
    scene = _scene(FLOOR, CUBE)
    clean = ScanConfig(density=200.0, noise=0.0)
    noisy = ScanConfig(density=200.0, noise=0.01)
    assert np.abs(scene_sdf_analytic(scene, scan_points(scene, clean).astype(np.float64))).max() < 1e-5
    pts = scan_points(scene, noisy, seed=2).astype(np.float64)
    top = pts[np.abs(pts[:, 0]) > 1.0]                      # floor points away from the cube: offset = z noise
    assert abs(top[:, 2].std() - 0.01) < 0.001
    assert abs(top[:, 2].mean()) < 0.001


def test_occlusion_removes_the_far_side():
    scene = _scene(FLOOR, CUBE, sensor=(-2.5, 0.0, 0.5))
    cfg = ScanConfig(density=400.0, noise=0.0)
    full = sample_scan(scene, cfg, occlusion=False).points
    seen = sample_scan(scene, cfg, occlusion=True).points
    far_face = lambda p: (np.abs(p[:, 0] - 0.5) < 1e-5) & (np.abs(p[:, 1]) < 0.5)   # noqa: E731  x = +0.5 face
    near_face = lambda p: (np.abs(p[:, 0] + 0.5) < 1e-5) & (np.abs(p[:, 1]) < 0.5)  # noqa: E731
    assert far_face(full).sum() > 200
    assert far_face(seen).sum() == 0, "the cube's far side is not visible from the sensor"
    assert near_face(seen).sum() == near_face(full).sum(), "the facing side is fully visible"
    # floor shadow behind the cube (low sensor): nothing directly behind it
    shadow = (seen[:, 0] > 0.6) & (seen[:, 0] < 1.2) & (np.abs(seen[:, 1]) < 0.3) & (seen[:, 2] < 0.01)
    assert not shadow.any()
    assert len(seen) < len(full)


def test_room_scan_is_deterministic_and_labelled():
    scene = generate_room(4)
    a = sample_scan(scene, ScanConfig(density=100.0), seed=3, occlusion=True)
    b = sample_scan(scene, ScanConfig(density=100.0), seed=3, occlusion=True)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.object_ids, b.object_ids)
    ids = {o.id for o in scene.objects}
    assert set(np.unique(a.object_ids)) <= ids
    # every labelled point lies on its object's surface (noise 5 mm)
    for oid in np.unique(a.object_ids)[:8]:
        obj = scene.object(int(oid))
        p = a.points[a.object_ids == oid].astype(np.float64)
        d = np.min([box_sdf(p, q.center, q.size, q.yaw) if q.shape == "box" else np.zeros(len(p))
                    for q in obj.parts], axis=0)
        assert np.abs(d).max() < 0.05
