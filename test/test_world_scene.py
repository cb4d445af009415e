"""Scene generation: determinism, JSON round trip, placement rules, config."""
import json

import numpy as np
import pytest

from demos_ros.core.config import ConfigError, load_section
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.geometry import footprint_sdf
from demos_ros.core.world.layout import generate_hall, generate_room, generate_scene, generate_street
from demos_ros.core.world.mesh import scene_mesh
from demos_ros.core.world.scene import FURNITURE_KINDS, Primitive, Scene, SceneFormatError
from demos_ros.core.world.semantics import build_semantics

SEEDS = [0, 1, 2, 3, 7]


@pytest.mark.parametrize("kind", ["room", "hall", "street"])
def test_same_seed_same_scene_other_seed_other_scene(kind):
    a = generate_scene(5, kind)
    b = generate_scene(5, kind)
    c = generate_scene(6, kind)
    assert a == b
    assert a.to_json() == b.to_json()
    assert a != c


@pytest.mark.parametrize("maker", [generate_room, generate_hall, generate_street])
def test_json_round_trip_is_exact(maker, tmp_path):
    scene = maker(3)
    again = Scene.from_json(scene.to_json())
    assert again == scene
    path = scene.save(tmp_path / "s.json")
    assert Scene.from_file(path) == scene
    # floats survive bit-exactly
    p0, p1 = scene.primitives()[5], again.primitives()[5]
    assert p0.center == p1.center and p0.yaw == p1.yaw


def test_malformed_description_raises_named_error():
    data = json.loads(generate_room(0).to_json())
    del data["objects"][0]["kind"]
    with pytest.raises(SceneFormatError, match="kind"):
        Scene.from_dict(data)
    with pytest.raises(SceneFormatError, match="JSON"):
        Scene.from_json("{not json")
    with pytest.raises(SceneFormatError, match="shape"):
        Primitive("sphere", (0, 0, 0), (1, 1, 1))


def _sample_footprint(p: Primitive, n=9):
    u = np.linspace(-0.5, 0.5, n)
    gx, gy = np.meshgrid(u * p.size[0], u * p.size[1])
    if p.shape == "cylinder":
        gx, gy = gx * 0.7, gy * 0.7
    c, s = np.cos(p.yaw), np.sin(p.yaw)
    return np.stack([p.center[0] + c * gx.ravel() - s * gy.ravel(), p.center[1] + s * gx.ravel() + c * gy.ravel()], 1)


@pytest.mark.parametrize("seed", SEEDS)
def test_furniture_does_not_overlap_and_stays_inside(seed):
    scene = generate_room(seed)
    furn = [o for o in scene.objects if o.kind in FURNITURE_KINDS | {"platform", "step"}]
    walls = scene.objects_of("wall")
    for i, a in enumerate(furn):
        pa = np.vstack([_sample_footprint(p) for p in a.parts])
        for w in walls:
            assert footprint_sdf(pa, w.parts[0]).min() > -1e-6, f"{a.kind} {a.id} inside a wall"
        for b in furn[i + 1:]:
            if {a.kind, b.kind} == {"platform", "step"}:
                continue
            d = min(footprint_sdf(pa, p).min() for p in b.parts)
            assert d > 0.0, f"{a.kind} {a.id} overlaps {b.kind} {b.id}"


@pytest.mark.parametrize("seed", SEEDS)
def test_rooms_have_doors_and_reachable_seats(seed):
    scene = generate_room(seed)
    assert scene.doors, "every room has a door opening"
    sem = build_semantics(scene)
    assert sem.seats, "every room has at least one seat (chairs >= 1 by default)"
    assert all(s.reachable for s in sem.seats)
    assert all(any(b.reachable) for b in sem.beds)
    for s in sem.seats:
        assert 0.38 <= s.height <= 0.48
    for b in sem.beds:
        assert 0.45 <= b.height <= 0.60


def test_street_has_its_parts():
    kinds = {o.kind for o in generate_street(1).objects}
    assert {"road", "kerb", "sidewalk", "pole", "facade"} <= kinds
    assert any("car" in {o.kind for o in generate_street(s).objects} for s in range(4))


def test_meshes_are_closed_and_outward():
    mesh = scene_mesh(generate_room(2))
    for k in np.unique(mesh.face_primitive)[:30]:
        v, f = mesh.primitive_submesh(int(k))
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
        assert volume > 0, "faces must wind outward (positive signed volume)"
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        assert np.all(counts == 2), "every edge shared by exactly two faces (closed)"


def test_config_section_loads_and_rejects_unknown_keys(tmp_path):
    cfg = WorldConfig.from_config()
    assert cfg.grid.body_radius == 0.25 and cfg.sdf.dim >= 2
    bad = tmp_path / "world.yaml"
    bad.write_text("world:\n  grid:\n    radius: 0.3\n")
    with pytest.raises(ConfigError, match="radius"):
        load_section(WorldConfig, "world", [bad])
    bad.write_text("world:\n  room:\n    doors: [0, 1]\n")
    with pytest.raises(ConfigError, match="door"):
        load_section(WorldConfig, "world", [bad])
