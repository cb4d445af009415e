"""Procedural scene generation from a seed (rooms, halls, streets).

``generate_room(seed)`` builds a room: floor slab, four walls with door
openings (lintels above), a walkable landing outside every door, an
optional ceiling, then furniture placed by rejection sampling: no two
footprints closer than ``furniture_gap``, nothing in front of doors, and
after every item the free floor (inflated by the body radius) must still
connect every door with every seat and bed approach point; an item that
breaks this is taken out again.  Everything is drawn from
``np.random.default_rng(seed)``, so a seed always gives the same scene.
"""
from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np

from demos_ros.core.world import furniture as fb
from demos_ros.core.world.config import GridConfig, RoomConfig, StreetConfig, WorldConfig
from demos_ros.core.world.geometry import footprint_sdf, primitive_aabb
from demos_ros.core.world.scene import Door, Primitive, Scene, SceneObject
from demos_ros.core.world.semantics import (
    bed_of, build_floor_grid, main_component, nearest_free_cell, seats_of,
)

log = logging.getLogger(__name__)

SLAB = 0.1           # thickness of floor/road slabs below z = 0
WALL_GAP = 0.02      # furniture stands this far from a wall

# Inward normals and yaw of the four walls: 0 south (y=0), 1 east (x=W), 2 north (y=D), 3 west (x=0).
_WALL_NORMAL = ((0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0))


class GenerationError(RuntimeError):
    """The generator could not build a valid scene from this seed and configuration."""


def _box(center, size, yaw=0.0) -> Primitive:
    return Primitive("box", tuple(float(v) for v in center), tuple(float(v) for v in size), float(yaw))


class _Ids:
    def __init__(self) -> None:
        self.n = 0

    def __call__(self) -> int:
        self.n += 1
        return self.n - 1


def _structure(rng, cfg: RoomConfig, ids: _Ids):
    """Floor, walls with doors, landings, ceiling; returns objects, doors, sizes."""
    W = rng.uniform(*cfg.width)
    D = rng.uniform(*cfg.depth)
    Hc = rng.uniform(*cfg.height)
    t = cfg.wall_thickness
    objs: list[SceneObject] = []
    objs.append(SceneObject(ids(), "floor", (W / 2, D / 2, -SLAB), 0.0, (W + 2 * t, D + 2 * t, SLAB),
                            (_box((W / 2, D / 2, -SLAB / 2), (W + 2 * t, D + 2 * t, SLAB)),)))
    n_doors = int(rng.integers(cfg.doors[0], cfg.doors[1] + 1))
    door_walls = set(int(k) for k in rng.choice(4, size=n_doors, replace=False))
    doors: list[Door] = []
    for k in range(4):
        # Wall k runs along u in [0, L] with its centre line at offset -t/2 outside the interior.
        L = W if k in (0, 2) else D
        def to_world(u, off, _k=k):
            if _k == 0:
                return (u, -off)
            if _k == 1:
                return (W + off, u)
            if _k == 2:
                return (W - u, D + off)
            return (-off, D - u)
        yaw = (0.0, np.pi / 2, np.pi, -np.pi / 2)[k]      # wall direction of increasing u
        segments = []                                       # (u0, u1, z0, z1)
        if k in door_walls:
            dw = rng.uniform(*cfg.door_width)
            if L < dw + 0.8:
                segments.append((-t, L + t, 0.0, Hc))
            else:
                uc = rng.uniform(0.4 + dw / 2, L - 0.4 - dw / 2)
                segments += [(-t, uc - dw / 2, 0.0, Hc), (uc + dw / 2, L + t, 0.0, Hc),
                             (uc - dw / 2, uc + dw / 2, cfg.door_height, Hc)]
                c = to_world(uc, t / 2)
                out_yaw = float(np.arctan2(-_WALL_NORMAL[k][1], -_WALL_NORMAL[k][0]))
                doors.append(Door(c, dw, cfg.door_height, out_yaw))
                lw = dw + 1.0
                lc = to_world(uc, t + cfg.landing_depth / 2)
                objs.append(SceneObject(ids(), "landing", (lc[0], lc[1], -SLAB), yaw, (lw, cfg.landing_depth, SLAB),
                                        (_box((lc[0], lc[1], -SLAB / 2), (lw, cfg.landing_depth, SLAB), yaw),)))
        else:
            segments.append((-t, L + t, 0.0, Hc))
        for u0, u1, z0, z1 in segments:
            c = to_world((u0 + u1) / 2, t / 2)
            size = (u1 - u0, t, z1 - z0)
            objs.append(SceneObject(ids(), "wall", (c[0], c[1], z0), yaw, size,
                                    (_box((c[0], c[1], (z0 + z1) / 2), size, yaw),)))
    has_ceiling = bool(rng.random() < cfg.ceiling_probability)
    if has_ceiling:
        objs.append(SceneObject(ids(), "ceiling", (W / 2, D / 2, Hc), 0.0, (W + 2 * t, D + 2 * t, SLAB),
                                (_box((W / 2, D / 2, Hc + SLAB / 2), (W + 2 * t, D + 2 * t, SLAB)),)))
    return objs, doors, W, D, Hc


def _footprint(obj: SceneObject) -> Primitive:
    return Primitive("box", (obj.position[0], obj.position[1], 0.5), (obj.size[0], obj.size[1], 1.0), obj.yaw)


class _Placer:
    """Rejection sampler of furniture footprints inside a W x D interior."""

    def __init__(self, rng, W, D, doors, cfg: RoomConfig, grid_cfg: GridConfig, scene_stub: Scene):
        self.rng, self.W, self.D, self.cfg, self.grid_cfg = rng, W, D, cfg, grid_cfg
        self.stub = scene_stub
        self.placed: list[SceneObject] = []
        # Door keep-out zones: 1.2 m deep in front of each door, door width + 0.5.
        self.keepout = []
        for d in doors:
            inward = np.array([-np.cos(d.yaw), -np.sin(d.yaw)])
            c = np.asarray(d.center) + inward * 0.6
            self.keepout.append(Primitive("box", (c[0], c[1], 0.5), (1.2, d.width + 0.5, 1.0),
                                          float(np.arctan2(inward[1], inward[0]))))
        self.targets = [np.asarray(d.center) - 0.6 * np.array([np.cos(d.yaw), np.sin(d.yaw)]) for d in doors]

    def _corners(self, xy, yaw, size):
        c, s = np.cos(yaw), np.sin(yaw)
        hx, hy = size[0] / 2, size[1] / 2
        loc = np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]])
        return xy + loc @ np.array([[c, s], [-s, c]])

    def fits(self, xy, yaw, size) -> bool:
        corners = self._corners(np.asarray(xy), yaw, size)
        if corners.min() < 0.0 or corners[:, 0].max() > self.W or corners[:, 1].max() > self.D:
            return False
        cand = Primitive("box", (xy[0], xy[1], 0.5), (size[0], size[1], 1.0), yaw)
        # sample the candidate footprint densely and test against placed footprints / keep-outs
        u = np.linspace(-0.5, 0.5, 7)
        gx, gy = np.meshgrid(u * size[0], u * size[1])
        c, s = np.cos(yaw), np.sin(yaw)
        pts = np.stack([xy[0] + c * gx.ravel() - s * gy.ravel(), xy[1] + s * gx.ravel() + c * gy.ravel()], axis=1)
        for other in [*(_footprint(o) for o in self.placed), *self.keepout]:
            if footprint_sdf(pts, other).min() < self.cfg.furniture_gap:
                return False
            oc = np.asarray(other.center[:2])[None]
            if footprint_sdf(oc, cand)[0] < self.cfg.furniture_gap:
                return False
        return True

    def connected(self, objects) -> bool:
        """Doors, seat and bed approach points share one free component."""
        grid = build_floor_grid(self.stub, self.grid_cfg, tuple(objects))
        free = grid.free_space(self.grid_cfg.body_radius)
        interior = free.sum() * grid.resolution ** 2
        if interior < self.cfg.min_free_fraction * self.W * self.D:
            return False
        labels = main_component(free)
        points = list(self.targets)
        for o in self.placed:
            points += [np.asarray(s.approach) for s in seats_of(o)]
            b = bed_of(o)
            if b is not None:
                points.append(None if b is None else b.approach)   # either side is enough
        comp = None
        for p in points:
            cands = [p] if not isinstance(p, tuple) else list(p)
            found = set()
            for q in cands:
                cell = nearest_free_cell(free, grid, q, 0.3)
                if cell is not None:
                    found.add(int(labels[cell[0], cell[1]]))
            if not found:
                return False
            if comp is None:
                comp = found
            else:
                comp = comp & found
                if not comp:
                    return False
        return True

    def wall_pose(self, size, k=None):
        k = int(self.rng.integers(4)) if k is None else k
        L = self.W if k in (0, 2) else self.D
        if L < size[1] + 0.1:
            return None
        u = self.rng.uniform(size[1] / 2 + 0.05, L - size[1] / 2 - 0.05)
        n = np.array(_WALL_NORMAL[k])
        off = size[0] / 2 + WALL_GAP
        base = {0: (u, 0.0), 1: (self.W, u), 2: (u, self.D), 3: (0.0, u)}[k]
        xy = np.asarray(base) + n * off
        return xy, float(np.arctan2(n[1], n[0]))

    def free_pose(self, size, jitter=0.0):
        xy = np.array([self.rng.uniform(0, self.W), self.rng.uniform(0, self.D)])
        yaw = float(self.rng.integers(4)) * np.pi / 2 + (self.rng.uniform(-jitter, jitter) if jitter else 0.0)
        return xy, yaw


def _place_furniture(rng, cfg: RoomConfig, placer: _Placer, ids: _Ids, fixed: list[SceneObject], Hc: float):
    def count(r):
        return int(rng.integers(r[0], r[1] + 1))

    plan = (["platform"] if rng.random() < cfg.platform_probability else []) + \
        ["bed"] * count(cfg.beds) + ["sofa"] * count(cfg.sofas) + ["shelf"] * count(cfg.shelves) + \
        ["table"] * count(cfg.tables) + ["column"] * count(cfg.columns) + ["chair"] * count(cfg.chairs)
    for kind in plan:
        for _ in range(cfg.placement_tries):
            if kind == "platform":
                size, step = fb.platform(rng)
                pose = placer.wall_pose((size[0] + step[0], size[1], size[2]))
            elif kind == "column":
                size, parts, seat_h = fb.column(rng, Hc)
                pose = placer.free_pose(size)
            else:
                size, parts, seat_h = getattr(fb, kind)(rng)
                if kind in ("bed", "sofa", "shelf"):
                    pose = placer.wall_pose(size)
                elif kind == "chair":
                    tables = [o for o in placer.placed if o.kind == "table"]
                    if tables and rng.random() < 0.6:
                        pose = _chair_at_table(rng, tables[int(rng.integers(len(tables)))], size)
                    elif rng.random() < 0.5:
                        pose = placer.wall_pose(size)
                    else:
                        pose = placer.free_pose(size, jitter=0.4)
                else:
                    pose = placer.free_pose(size)
            if pose is None:
                continue
            xy, yaw = pose
            if kind == "platform":
                total = (size[0] + step[0], size[1], size[2])
                if not placer.fits(xy, yaw, total):
                    continue
                objs = _platform_objects(ids, xy, yaw, size, step)
            else:
                if not placer.fits(xy, yaw, size):
                    continue
                objs = [fb.place(ids(), kind, xy, yaw, size, parts, seat_h)]
            placer.placed += objs
            if placer.connected(fixed + placer.placed):
                break
            del placer.placed[-len(objs):]
    return placer.placed


def _chair_at_table(rng, tbl: SceneObject, size):
    """A chair pulled out from one side of a table, facing it."""
    side = int(rng.integers(4))
    ax = np.array([np.cos(tbl.yaw), np.sin(tbl.yaw)])
    ay = np.array([-ax[1], ax[0]])
    out = [ax, -ax, ay, -ay][side]
    half = (tbl.size[0] if side < 2 else tbl.size[1]) / 2
    gap = rng.uniform(0.55, 0.8)
    xy = np.asarray(tbl.position[:2]) + out * (half + gap + size[0] / 2)
    facing = -out
    return xy, float(np.arctan2(facing[1], facing[0]))


def _platform_objects(ids: _Ids, xy, yaw, size, step):
    """Platform against the wall plus its step in front (``xy`` is the pair's centre)."""
    d_total = size[0] + step[0]
    c, s = np.cos(yaw), np.sin(yaw)
    fwd = np.array([c, s])
    p_xy = np.asarray(xy) - fwd * (d_total / 2 - size[0] / 2)
    s_xy = np.asarray(xy) + fwd * (d_total / 2 - step[0] / 2)
    plat = fb.place(ids(), "platform", p_xy, yaw, size, [("box", (0, 0, (size[2] + SLAB) / 2 - SLAB), (size[0], size[1], size[2] + SLAB))])
    stp = fb.place(ids(), "step", s_xy, yaw, step, [("box", (0, 0, (step[2] + SLAB) / 2 - SLAB), (step[0], step[1], step[2] + SLAB))])
    return [plat, stp]


def _bounds_of(objs: list[SceneObject]) -> tuple[float, float, float, float]:
    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for o in objs:
        for p in o.parts:
            a, b = primitive_aabb(p)
            lo = np.minimum(lo, a[:2])
            hi = np.maximum(hi, b[:2])
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def generate_room(seed: int, cfg: WorldConfig = WorldConfig(), name: str = "room") -> Scene:
    """Procedural room from ``seed`` (deterministic)."""
    rng = np.random.default_rng(seed)
    ids = _Ids()
    fixed, doors, W, D, Hc = _structure(rng, cfg.room, ids)
    stub = Scene(f"{name}_{seed:05d}", "room", seed, _bounds_of(fixed), Hc + SLAB, tuple(fixed), tuple(doors))
    placer = _Placer(rng, W, D, doors, cfg.room, cfg.grid, stub)
    furniture = _place_furniture(rng, cfg.room, placer, ids, fixed, Hc)
    objects = tuple(fixed + furniture)
    # Sensor: a free interior point (largest component), at head height.
    scene = replace(stub, objects=objects)
    grid = build_floor_grid(scene, cfg.grid)
    free = grid.free_space(max(cfg.grid.body_radius, 0.4))
    centers = grid.cell_center(np.argwhere(free))
    inside = (centers[:, 0] > 0.3) & (centers[:, 0] < W - 0.3) & (centers[:, 1] > 0.3) & (centers[:, 1] < D - 0.3)
    centers = centers[inside]
    if len(centers) == 0:
        raise GenerationError(f"room seed {seed}: no free floor left for the sensor; relax the furniture counts")
    sx, sy = centers[int(rng.integers(len(centers)))]
    sensor = (float(sx), float(sy), float(min(rng.uniform(1.4, 1.8), Hc - 0.2)))
    return replace(scene, sensor=sensor)


def generate_hall(seed: int, cfg: WorldConfig = WorldConfig()) -> Scene:
    """A large, sparsely furnished hall (shelves, columns, a table) for vehicle scenarios."""
    hall = replace(cfg.room, width=(12.0, 16.0), depth=(9.0, 12.0), height=(3.5, 4.5), door_width=(2.0, 3.0),
                   door_height=3.0, doors=(2, 2), tables=(0, 1), chairs=(0, 2), sofas=(0, 0), beds=(0, 0),
                   shelves=(2, 4), columns=(1, 3), platform_probability=0.0, ceiling_probability=0.0)
    return generate_room(seed, replace(cfg, room=hall), name="hall")


def generate_street(seed: int, cfg: WorldConfig = WorldConfig()) -> Scene:
    """Procedural street along x: road, kerbs, sidewalks, facades, poles, parked cars, benches."""
    sc: StreetConfig = cfg.street
    rng = np.random.default_rng(seed)
    ids = _Ids()
    L = rng.uniform(*sc.length)
    rw = rng.uniform(*sc.road_width)
    sw = rng.uniform(*sc.sidewalk_width)
    kh, kw = sc.kerb_height, sc.kerb_width
    objs: list[SceneObject] = []

    def slab(kind, cy, width, top):
        h = top + SLAB
        objs.append(SceneObject(ids(), kind, (L / 2, cy, -SLAB), 0.0, (L, width, h),
                                (_box((L / 2, cy, top - h / 2), (L, width, h)),)))

    slab("road", 0.0, rw, 0.0)
    for sy in (-1, 1):
        slab("kerb", sy * (rw / 2 + kw / 2), kw, kh)
        slab("sidewalk", sy * (rw / 2 + kw + sw / 2), sw, kh)
        fy = sy * (rw / 2 + kw + sw + 0.15)
        objs.append(SceneObject(ids(), "facade", (L / 2, fy, 0.0), 0.0, (L, 0.3, sc.facade_height),
                                (_box((L / 2, fy, sc.facade_height / 2 - SLAB / 2), (L, 0.3, sc.facade_height + SLAB)),)))
        # poles near the kerb
        x = rng.uniform(1.0, sc.pole_spacing[0])
        while x < L - 0.5:
            py = sy * (rw / 2 + kw + 0.4)
            h = rng.uniform(3.5, 5.0)
            objs.append(SceneObject(ids(), "pole", (x, py, kh), 0.0, (0.14, 0.14, h),
                                    (Primitive("cylinder", (x, py, kh + h / 2), (0.14, 0.14, h)),)))
            x += rng.uniform(*sc.pole_spacing)
        # parked cars in the lane next to the kerb
        x = 0.5
        while x + 6.0 <= L:
            if rng.random() < sc.parked_car_probability:
                size, parts, _ = fb.car(rng)
                cx = x + 3.0 + rng.uniform(-0.4, 0.4)
                cy = sy * (rw / 2 - size[1] / 2 - 0.15)
                yaw = 0.0 if sy > 0 else np.pi
                objs.append(fb.place(ids(), "car", (cx, cy), yaw, size, parts))
            x += 6.0
    # benches on the sidewalks, backs to the facades
    n_b = int(rng.integers(sc.benches[0], sc.benches[1] + 1))
    for _ in range(n_b):
        size, parts, seat_h = fb.bench(rng)
        sy = 1 if rng.random() < 0.5 else -1
        bx = rng.uniform(2.0, L - 2.0)
        by = sy * (rw / 2 + kw + sw - size[0] / 2 - 0.05)
        if sw < size[0] + 1.2:
            continue
        cand = Primitive("box", (bx, by, 0.5), (size[1] + 0.3, size[0] + 0.3, 1.0))
        clash = any(footprint_sdf(np.array([p.center[:2]]), cand)[0] < 0.3
                    for o in objs if o.kind in ("pole", "bench") for p in o.parts)
        if clash:
            continue
        objs.append(fb.place(ids(), "bench", (bx, by), -sy * np.pi / 2, size, parts, seat_h, z0=kh))
    bounds = _bounds_of(objs)
    sensor = (float(rng.uniform(0.3, 0.7) * L), float(rng.choice([-1, 1]) * (rw / 2 + kw + sw * 0.6)), kh + 1.6)
    return Scene(f"street_{seed:05d}", "street", seed, bounds, sc.facade_height, tuple(objs), (), sensor)


def generate_scene(seed: int, kind: str = "room", cfg: WorldConfig = WorldConfig()) -> Scene:
    """Dispatch to :func:`generate_room`, :func:`generate_hall` or :func:`generate_street`."""
    makers = {"room": generate_room, "hall": generate_hall, "street": generate_street}
    if kind not in makers:
        raise ValueError(f"unknown scene kind {kind!r}; use one of {sorted(makers)}")
    return makers[kind](seed, cfg)
