"""Picture of a generated scene: top-down plan (footprints, free floor, seats,
beds, doors, a planned path) and a perspective view of its scan; or, with
``--scenario``, three top-down snapshots of a scenario's cloud stream.

    python -m demos_ros.core.render.scene --seed 0 --kind room --out /tmp/room.png
    python -m demos_ros.core.render.scene --scenario forklift_across --out /tmp/fork.png
"""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from demos_ros.core import polyline
from demos_ros.core.body.model import BodyModel
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pedestrian import Pedestrians
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.planner import Planner
from demos_ros.core.world.scan import sample_scan
from demos_ros.core.world.scenarios import build_scenario
from demos_ros.core.world.semantics import build_semantics

log = logging.getLogger(__name__)

_COLORS = {"wall": "0.3", "facade": "0.35", "table": "tab:brown", "chair": "tab:orange", "sofa": "tab:red",
           "bed": "tab:purple", "shelf": "tab:olive", "column": "0.5", "platform": "tab:cyan", "step": "tab:blue",
           "pole": "k", "car": "tab:blue", "bench": "tab:orange", "kerb": "0.6"}


def _save(fig, out, dpi: int) -> Path:
    """Lay out, write and close ``fig`` as ``out`` (parents created)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def render(scene, cfg: WorldConfig, out: Path, occlusion: bool = True, seed: int = 0) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    sem = build_semantics(scene, cfg.grid, cfg.planner.snap_radius)
    g = sem.grid
    fig = plt.figure(figsize=(14, 6.5))
    ax = fig.add_subplot(1, 2, 1)
    x0, y0 = g.origin
    H, W = g.shape
    extent = (x0, x0 + W * g.resolution, y0, y0 + H * g.resolution)
    img = np.where(sem.free, 1.0, np.where(g.walkable, 0.75, 0.45))
    ax.imshow(img, origin="lower", extent=extent, cmap="gray", vmin=0, vmax=1)
    for obj in scene.objects:
        if obj.kind in ("floor", "landing", "road", "sidewalk", "ceiling"):
            continue
        for p in obj.parts:
            if p.shape == "cylinder":
                ax.add_patch(plt.Circle(p.center[:2], p.size[0] / 2, color=_COLORS.get(obj.kind, "g"), alpha=0.8))
                continue
            c, s = np.cos(p.yaw), np.sin(p.yaw)
            hx, hy = p.size[0] / 2, p.size[1] / 2
            loc = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
            ax.add_patch(Polygon(np.asarray(p.center[:2]) + loc @ np.array([[c, s], [-s, c]]),
                                 closed=True, color=_COLORS.get(obj.kind, "g"), alpha=0.7))
    for st in sem.seats:
        ax.plot(*st.position[:2], "o", color="gold", ms=5)
        ax.arrow(st.position[0], st.position[1], 0.3 * np.cos(st.yaw), 0.3 * np.sin(st.yaw), color="gold", width=0.02)
        ax.plot(*st.approach, "x", color="green" if st.reachable else "red")
    for b in sem.beds:
        for a, ok in zip(b.approach, b.reachable):
            ax.plot(*a, "x", color="green" if ok else "red")
    for d in scene.doors:
        ax.plot(*d.center, "s", color="lime", ms=7)
    ax.plot(*scene.sensor[:2], "*", color="magenta", ms=12)
    planner = Planner(g, cfg.grid.body_radius, cfg.planner)
    targets = [s.approach for s in sem.seats if s.reachable]
    start = (np.asarray(scene.doors[0].center) + 0.8 * np.array([np.cos(scene.doors[0].yaw), np.sin(scene.doors[0].yaw)])
             if scene.doors else np.array([g.origin[0] + 1.0, 0.0]))
    if targets:
        path = planner.try_plan(start, targets[-1])
        if path is not None:
            ax.plot(path.points[:, 0], path.points[:, 1], "-", color="tab:green", lw=2)
    ax.set_title(f"{scene.scene_id}: free floor (white), walkable (light), seats, doors, sensor *")
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])

    cloud = sample_scan(scene, cfg.scan, seed=seed, occlusion=occlusion).points
    if len(cloud) > 60000:
        cloud = cloud[np.random.default_rng(0).choice(len(cloud), 60000, replace=False)]
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    keep = cloud[:, 2] < min(scene.height - 0.2, 2.4)          # ceiling cut away for the view
    c = cloud[keep]
    ax3.scatter(c[:, 0], c[:, 1], c[:, 2], c=c[:, 2], s=0.3, cmap="viridis")
    ax3.set_title(f"scan ({'occluded from sensor' if occlusion else 'all surfaces'}), {len(cloud)} pts")
    ax3.view_init(elev=35, azim=-60)
    span = np.ptp(c, axis=0)
    ax3.set_box_aspect((span[0], span[1], max(span[2], 0.5)))
    return _save(fig, out, dpi=90)


def render_scenario(name: str, seed: int, cfg: WorldConfig, out: Path, people=None) -> Path:
    """Top-down picture of a scenario: body path, obstacle tracks, cloud snapshots at three times.

    ``people``: the factory of the scenario's people (see ``build_scenario``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = build_scenario(name, seed, cfg, people)
    static = sample_scan(sc.scene, cfg.scan, seed=seed).points
    ds = sc.dynamic(static, cfg.dynamic.rate)
    path = sc.reference_path
    t_mid = 0.5 * path.length / sc.body_speed
    times = [max(t_mid - 1.5, 0.0), t_mid, t_mid + 1.5]
    fig, axs = plt.subplots(1, 3, figsize=(18, 6))
    for ax, t in zip(axs, times):
        cloud = ds.cloud_at(t)
        st = cloud[: len(static)]
        low = st[(st[:, 2] > 0.05) & (st[:, 2] < 2.0)]
        ax.scatter(low[:, 0], low[:, 1], s=0.2, c="0.6")
        dynp = cloud[len(static):]
        if len(dynp):
            ax.scatter(dynp[:, 0], dynp[:, 1], s=0.6, c="tab:red")
        ax.plot(path.points[:, 0], path.points[:, 1], "-", color="tab:green", lw=1.5)
        ax.plot(*polyline.point_at(path.points, [t * sc.body_speed])[0], "o", color="tab:green", ms=9)
        for o in sc.obstacles:
            w = o.trajectory.waypoints
            ax.plot(w[:, 0], w[:, 1], "--", color="tab:red", lw=0.8)
        g = sc.goal_at(t)
        ax.plot(g[0], g[1], "*", color="gold", ms=14)
        ax.set_aspect("equal")
        ax.set_title(f"{name} seed {seed}: t = {t:.1f} s ({len(cloud)} pts)")
    return _save(fig, out, dpi=80)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--kind", default="room", choices=["room", "hall", "street"])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--no-occlusion", action="store_true", help="scan all surfaces, not only visible ones")
    ap.add_argument("--scenario", default=None, help="draw a scenario preset instead (e.g. person_crossing)")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO)
    cfg = WorldConfig.from_config()
    if a.scenario:
        people = Pedestrians(BodyModel.from_config(), MotionConfig.from_config(), cfg.dynamic.density)
        log.info("wrote %s", render_scenario(a.scenario, a.seed, cfg, a.out, people))
        return 0
    scene = generate_scene(a.seed, a.kind, cfg)
    path = render(scene, cfg, a.out, occlusion=not a.no_occlusion, seed=a.seed)
    log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
