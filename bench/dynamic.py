"""Benchmark of online synthesis in dynamic and static scenes: DEMOS against its two baselines.

    .venv/bin/python bench/dynamic.py [--json PATH] [--seeds 2] [--seconds 15] [--quick] [--videos DIR]
                                      [--scenes room,person_crossing] [--methods demos]

For every scenario preset (person crossing, two people towards, forklift across, doorway
blocked, goal moved, street traffic) and static procedural rooms, N seeds each, the shipped
networks synthesise one body with ``demos`` (the paper's loop), ``concat`` (intuitive
concatenation) and ``iterative`` (pure iterative) in one run, with a new scene cloud every third
tick (30 Hz ticks, one thread).  Per run, from the executed frames and their SMPL-X bodies:

* goal reached (within ``synthesis.loop.goal_tolerance``), the time to it and the final horizontal distance to the goal;
* collisions with moving obstacles: frames where a body vertex (every 8th) comes within 2 cm
  of an obstacle's surface points, and whether a run had any;
* non-collision (share of vertices with scene SDF > 0) and contact (a vertex within 2 cm of
  the scene) with the static scene, averaged over frames;
* stance-foot skating p95 (horizontal speed of a foot joint below 5 cm over the floor), the
  largest frame-to-frame joint step, joint jerk p95 (third differences, m/s³);
* divergence: the pelvis leaving a plausible height (0.2–1.3 m above the floor) or the
  walkable floor of the world's planner, or a frame the synthesiser held because its pelvis
  would have jumped more than ``synthesis.loop.max_step``;
* responsiveness: for runs with moving obstacles, the time from an obstacle first coming
  within 1 m of the planned route (the latent buffer S̈_T, 2 s ahead) to the next second of
  the route moving by more than 10 cm from what was planned for it then;
* per-tick time p50/p99 split into perception, networks, blending and A*.

Prints a table per method (means over runs) and a JSON object; ``--videos DIR`` also writes
``DIR/<scene>.mp4`` per scene for seed 0: the methods side by side at the same tick, the moving
obstacles in red (``--video-every`` frames apart).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402
from demos_ros.core.body.model import BodyModel, BodyParams  # noqa: E402
from demos_ros.core.nets.bundle import load_networks  # noqa: E402
from demos_ros.core.synthesis.cli import render_side_by_side  # noqa: E402
from demos_ros.core.synthesis.config import SynthesisConfig  # noqa: E402
from demos_ros.core.synthesis.offline import room_source, scenario_source, synthesise  # noqa: E402
from demos_ros.core.synthesis.synthesiser import METHODS  # noqa: E402
from demos_ros.core.world.config import WorldConfig  # noqa: E402
from demos_ros.core.world.planner import Planner  # noqa: E402
from demos_ros.core.world.scenarios import SCENARIOS, ScenarioError  # noqa: E402
from demos_ros.core.world.sdf import build_sdf  # noqa: E402

FEET = (10, 11)          # SMPL-X left_foot, right_foot
VERTEX_STRIDE = 8        # every 8th vertex for the obstacle distances
NEAR = 30                # frames (1 s) of the planned route compared for the responsiveness


def bodies(body_model: BodyModel, rec) -> tuple[np.ndarray, np.ndarray]:
    """(T, V, 3) vertices and (T, 55, 3) joints of a record."""
    V, J = [], []
    with torch.no_grad():
        for a in range(0, len(rec.t), 240):
            s = slice(a, a + 240)
            out = body_model.forward(BodyParams(t=rec.t[s], r=rec.r6[s], betas=np.broadcast_to(rec.betas, (len(rec.t[s]), 10)),
                                                body_pose=rec.body_pose[s], hand_pose=rec.hand_pca[s]))
            V.append(out.vertices.numpy())
            J.append(out.joints.numpy())
    return np.concatenate(V), np.concatenate(J)


def run_metrics(result, source, body_model, world: WorldConfig, fps: float) -> dict:
    rec, frames = result.record, result.frames
    verts, joints = bodies(body_model, rec)
    T = len(rec.t)
    m = {"goal_reached": result.summary["goal_reached"], "time_to_goal_s": result.summary["time_to_goal_s"],
         "final_distance_m": result.summary["final_distance_to_goal_m"]}          # to the last goal, horizontal
    # moving obstacles
    hits = np.zeros(T, bool)
    for k in range(T):
        t = k / fps
        for o in source.obstacles:
            if not o.is_active(t):
                continue
            p = o.points_at(t)
            v = verts[k, ::VERTEX_STRIDE]
            lo, hi = v.min(0) - 0.05, v.max(0) + 0.05
            near = p[np.all((p >= lo) & (p <= hi), axis=1)]
            if len(near) and (np.linalg.norm(v[:, None] - near[None], axis=-1).min() < 0.02):
                hits[k] = True
    m["collision_frames"] = int(hits.sum())
    m["collided"] = bool(hits.any())
    # static scene
    if source.scene is not None:
        sdf = build_sdf(source.scene, world.sdf)
        d = sdf.distance(verts.reshape(-1, 3)).reshape(T, -1)
        m["non_collision"] = float((d > 0).mean(1).mean())
        m["contact"] = float((d < 0.02).any(1).mean())
        foot_h = sdf.distance(joints[:, FEET].reshape(-1, 3)).reshape(T, 2)
        planner = Planner.from_scene(source.scene, world.grid, world.planner)
        off_floor = ~planner.is_free(rec.t[:, :2])
        floor_z = np.percentile(source.static_points[:, 2], 2)
        h = rec.t[:, 2] - floor_z
        m["diverged"] = bool(((h < 0.2) | (h > 1.3)).any() or off_floor.mean() > 0.1)
    else:
        foot_h = joints[:, FEET, 2] - np.percentile(source.cloud_at(0.0)[:, 2], 2)
        m["diverged"] = False
    m["held_frames"] = sum("diverged" in e for f in frames for e in f.events)     # the synthesiser's own guard
    m["diverged"] = bool(m["diverged"] or m["held_frames"])
    planted = (foot_h[1:] < 0.05) & (foot_h[:-1] < 0.05)                               # (T-1, 2)
    speed = np.linalg.norm(np.diff(joints[:, FEET, :2], axis=0), axis=-1)                # (T-1, 2) m/frame
    m["skating_p95_cm"] = float(np.percentile(speed[planted], 95) * 100) if planted.any() else float("nan")
    m["max_joint_step_cm"] = float(np.linalg.norm(np.diff(joints, axis=0), axis=-1).max() * 100)
    jerk = np.linalg.norm(np.diff(joints, n=3, axis=0), axis=-1) * fps ** 3
    m["jerk_p95"] = float(np.percentile(jerk, 95))
    # responsiveness
    m["response_s"] = None
    if source.obstacles:
        entered = None
        for k, f in enumerate(frames):
            route = f.plan_t[0]                                                        # (K, 3) S̈_T
            t = k / fps
            close = [np.min(np.linalg.norm(o.points_at(t)[::16, None, :2] - route[None, :, :2], axis=-1))
                     for o in source.obstacles if o.is_active(t)]
            if entered is None and close and min(close) < 1.0:
                entered, ref = k, route
            elif entered is not None and k - entered >= len(ref) - NEAR:
                break                                                                   # no change within 2 s
            elif entered is not None and np.linalg.norm(route[:NEAR] - ref[k - entered:k - entered + NEAR], axis=-1).max() > 0.10:
                m["response_s"] = (k - entered) / fps
                break
    m["tick_ms"] = result.summary["tick_ms"]
    m["parts_ms"] = result.summary["parts_ms"]
    return m


def main() -> int:
    logging.basicConfig(level=logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--quick", action="store_true", help="1 seed, 6 s, two scenes")
    ap.add_argument("--videos", type=Path, default=None,
                    help="write DIR/<scene>.mp4 for seed 0: the methods side by side, moving obstacles in red")
    ap.add_argument("--video-every", type=int, default=3, help="draw every n-th frame into the videos")
    ap.add_argument("--weights", type=Path, default=None)
    ap.add_argument("--scenes", default=None, help="comma-separated subset of 'room' and the presets (default: all)")
    ap.add_argument("--methods", default=None, help="comma-separated subset of the methods (default: all)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)       # subnormal floats slow the networks' CPU kernels
    world, cfg, body_model = WorldConfig.from_config(), SynthesisConfig.from_config(), BodyModel.from_config()
    nets = load_networks(a.weights)
    scenes = ["room"] + sorted(SCENARIOS)
    seeds, seconds = (1, 6.0) if a.quick else (a.seeds, a.seconds)
    if a.quick:
        scenes = ["room", "person_crossing"]
    if a.scenes:
        unknown = sorted(set(a.scenes.split(",")) - set(scenes))
        if unknown:
            ap.error(f"--scenes: unknown {unknown}; choose from {scenes}")
        scenes = [s for s in scenes if s in a.scenes.split(",")]
    methods = METHODS if not a.methods else tuple(m for m in METHODS if m in a.methods.split(","))
    if not methods:
        ap.error(f"--methods: none of {a.methods!r} is one of {list(METHODS)}")
    runs = []
    t0 = time.perf_counter()
    for scene in scenes:
        for seed in range(seeds):
            try:
                source = room_source(seed, world, "room", graph_cfg=cfg.graph) if scene == "room" else \
                    scenario_source(scene, seed, world, body_model)
            except ScenarioError as exc:
                print(f"skip {scene} seed {seed}: {exc}")
                continue
            shown = {}
            for method in methods:
                res = synthesise(source, nets, body_model, cfg, seconds, method, seed)
                m = run_metrics(res, source, body_model, world, cfg.loop.rate_hz)
                runs.append({"scene": scene, "seed": seed, "method": method, **m})
                print(f"{scene:20s} seed {seed} {method:9s} goal {'yes' if m['goal_reached'] else 'no ':3s} "
                      f"final {np.nan if m['final_distance_m'] is None else m['final_distance_m']:.2f} m "
                      f"coll {m['collision_frames']:3d} skate95 {m['skating_p95_cm']:.1f} cm step {m['max_joint_step_cm']:.1f} cm "
                      f"tick {m['tick_ms']['p50']:.1f}/{m['tick_ms']['p99']:.1f} ms", flush=True)
                if a.videos is not None and seed == 0:
                    shown[method] = res
            if shown:
                render_side_by_side(shown, source, body_model, a.videos / f"{scene}.mp4", a.video_every)
    table = {}
    for method in methods:
        rs = [r for r in runs if r["method"] == method]
        static = [r for r in rs if r["scene"] == "room"]
        mean = lambda k, rr=rs: float(np.nanmean([np.nan if r.get(k) is None else float(r[k]) for r in rr])) if rr else float("nan")  # noqa: E731
        table[method] = {"runs": len(rs), "goal_reached": mean("goal_reached"), "time_to_goal_s": mean("time_to_goal_s"),
                         "collided": mean("collided"), "non_collision": mean("non_collision"), "contact": mean("contact"),
                         "skating_p95_cm": mean("skating_p95_cm"), "max_joint_step_cm": max((r["max_joint_step_cm"] for r in rs), default=float("nan")),
                         "jerk_p95": mean("jerk_p95"), "diverged": mean("diverged"), "response_s": mean("response_s"),
                         "static_goal_reached": mean("goal_reached", static), "static_non_collision": mean("non_collision", static),
                         "static_final_distance_m": mean("final_distance_m", static),
                         "tick_p50_ms": float(np.median([r["tick_ms"]["p50"] for r in rs])),
                         "tick_p99_ms": float(np.median([r["tick_ms"]["p99"] for r in rs]))}
    cols = ["goal_reached", "time_to_goal_s", "collided", "non_collision", "contact", "skating_p95_cm",
            "max_joint_step_cm", "jerk_p95", "diverged", "response_s", "static_goal_reached", "static_final_distance_m", "tick_p50_ms", "tick_p99_ms"]
    print("\n| method | " + " | ".join(cols) + " |\n|---|" + "---|" * len(cols))
    for method, row in table.items():
        print(f"| {method} | " + " | ".join(f"{row[c]:.3g}" for c in cols) + " |")
    emit_json({"seconds": seconds, "seeds": seeds, "scenes": scenes, "wall_s": time.perf_counter() - t0,
               "load_average": os.getloadavg(), "table": table, "runs": runs}, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
