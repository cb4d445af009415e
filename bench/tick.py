"""Benchmark of one tick of the online DEMOS loop (issue "Step 7": p50 <= 8 ms, p99 <= 15 ms, one thread).

    .venv/bin/python bench/tick.py [--json PATH] [--batches 1 4] [--ticks 150] [--points 300000]
                                   [--scene-ticks 1 3] [--quick]

One torch thread (``torch.set_num_threads(1)``, ``OMP_NUM_THREADS=1``), the shipped
networks, a procedural room (``room_source``, seed 0) scanned densely enough to be
sub-sampled to ``--points`` static points, and a person walking across the room
(the procedural gait, :class:`~demos_ros.core.procedural.pedestrian.Pedestrians`):
a new cloud (static points + the person at that time) every third tick, as a
30 Hz node would receive them.  For B = 1 and B = 4 bodies (each from a start
far from its goal in the room's largest walkable region) the synthesiser
(``method = demos``, ``config/synthesis.yaml``) runs 3 warm-up ticks (reported apart: the
first traces the networks) and ``--ticks`` timed ticks; per tick:

* **ingestion**: ``Synthesiser.update_scene`` (the cloud indexed at both voxel
  sizes and the elevation graph), on the ticks with a new cloud;
* **scene**, **perception**, **networks**, **blending**, **astar**: the synthesiser's own
  per-tick timings (``SynthesisFrame.timings``; scene: the slice of a cloud in preparation);
* **joints**: the execution frame's joints (the prior's decoder + skinning);
* **other**: the rest of the tick (goal checks, no-skating, grounding...);

p50 / p99 of the whole tick (wall clock, and the thread's CPU time, less sensitive to other
work on a shared machine) and of each part (over every tick; ingestion also
over its own ticks).  In the same run, interleaved tick by tick so that load
changes hit both alike: the **networks alone** (RouteNet + PoseNet on the
first tick's inputs, eager: the baseline the tick is compared with; tick /
networks ratios reported) and the **reference ingestion** (the straightforward
composition: each scene cloud voxelised from the whole cloud at its own voxel
size, and the graph; on the first five clouds its maps, crops and graph are
checked equal to the synthesiser's).
A cProfile top 20 (by own time) of ``update_scene`` on ten of the clouds, after the timed
ticks, is kept in the output, and the time of each stage of ``prepare_scene_stages`` on them.

Each batch size runs once per ``--scene-ticks`` value (``loop.scene_ticks``): 1 is the
one-shot ingestion in ``update_scene`` (the baseline row), 3 the staged one (a third of the
stages at the start of each of the next three ``step`` calls, the cloud in use at the third;
the ticks from a cloud to the tick that uses it are reported, and the scene in use then is
checked equal to the reference's as above).

Numbers come from a shared 2-core machine (+-30 % between runs); the load
average is recorded with them.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import cProfile
import dataclasses
import io
import pstats
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402
from demos_ros.core.body.model import BodyModel  # noqa: E402
from demos_ros.core.nets.bundle import load_networks  # noqa: E402
from demos_ros.core.perception import SceneCloud  # noqa: E402
from demos_ros.core.perception.cloud import voxel_downsample  # noqa: E402
from demos_ros.core.procedural.config import MotionConfig  # noqa: E402
from demos_ros.core.procedural.pedestrian import Pedestrians  # noqa: E402
from demos_ros.core.synthesis.config import SynthesisConfig  # noqa: E402
from demos_ros.core.synthesis.elevation_graph import ElevationGraph  # noqa: E402
from demos_ros.core.synthesis.offline import far_apart  # noqa: E402
from demos_ros.core.synthesis.synthesiser import Synthesiser, prepare_scene_stages  # noqa: E402
from demos_ros.core.synthesis.tick_inputs import tick_inputs  # noqa: E402
from demos_ros.core.world import dynamic as dyn  # noqa: E402
from demos_ros.core.world.config import WorldConfig  # noqa: E402
from demos_ros.core.world.layout import generate_scene  # noqa: E402
from demos_ros.core.world.scan import sample_scan  # noqa: E402

WARMUP = 3                            # ticks before the timed ones (the first traces the networks, ~1 s)
CLOUD_EVERY = 3                       # a new cloud every third tick (10 Hz clouds, 30 Hz ticks)
PARTS = ("ingestion", "scene", "perception", "networks", "blending", "astar", "joints", "other")
SCAN_DENSITY = 400.0                  # points per m^2 of the world's scan (config/world.yaml)


# -- the scene ----------------------------------------------------------------------
def room_stream(seed: int, n_points: int, world: WorldConfig, body_model: BodyModel, cfg: SynthesisConfig):
    """(DynamicScene of a room with a person walking across it, starts (4, 3), goals (4, 2)) for
    ``n_points`` static points (a random sub-set of a denser scan: the scan's order, no spatial order)."""
    scene = generate_scene(seed, "room", world)
    sparse = sample_scan(scene, world.scan, seed=seed).points.astype(np.float32)
    density = SCAN_DENSITY * 1.2 * n_points / max(len(sparse), 1)             # enough to sub-sample n_points
    dense = sample_scan(scene, dataclasses.replace(world.scan, density=density), seed=seed).points
    rng = np.random.default_rng(seed)
    static = dense[rng.choice(len(dense), min(n_points, len(dense)), replace=False)].astype(np.float32)
    pairs = [far_apart(static, cfg.graph, seed + k) for k in range(5)]          # ((x, y, yaw), (x, y))
    starts = np.array([s for s, _ in pairs[:4]])
    goals = np.array([g for _, g in pairs[:4]])
    (px, py, _), person_goal = pairs[4]                                           # the person's own walk
    walk = dyn.Trajectory(np.array([(px, py), person_goal]), world.dynamic.person_speed, start_time=0.5)
    people = Pedestrians(body_model, MotionConfig(), world.dynamic.density)
    person = dyn.person("walking_person", walk, people, rng)
    return dyn.DynamicScene(static, [person]), starts, goals


# -- timing helpers -------------------------------------------------------------------
class TimedJoints:
    """The synthesiser's joint decoder, timing each call into ``spent`` (s)."""

    def __init__(self, inner) -> None:
        self.inner, self.spent = inner, 0.0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def joints_and_pose(self, *args):
        t = time.perf_counter()
        out = self.inner.joints_and_pose(*args)
        self.spent += time.perf_counter() - t
        return out


def stats_ms(a) -> dict:
    a = np.asarray(a, np.float64) * 1e3
    if not a.size:
        return {"p50": float("nan"), "p99": float("nan"), "n": 0}
    return {"p50": float(np.median(a)), "p99": float(np.percentile(a, 99)), "mean": float(a.mean()), "n": int(a.size)}


def reference_ingestion(points: np.ndarray, synth: Synthesiser):
    """The scene clouds (each from the whole cloud) and the graph: the straightforward ingestion."""
    cfg = synth.cfg
    pts = np.asarray(points, np.float32)
    perception = SceneCloud.from_points(pts, cfg.perception)
    crop = SceneCloud.from_points(voxel_downsample(pts, cfg.loop.crop_voxel),
                                  dataclasses.replace(cfg.perception, voxel_size=0.0))
    g = synth.graph
    graph = ElevationGraph.build(pts, g.origin + 0.5 * np.asarray(g.shape) * g.cfg.cell, g.z_floor, g.cfg,
                                 bounds=g.bounds)
    return perception, crop, graph


def same_ingestion(synth: Synthesiser, ref) -> bool:
    """Whether the synthesiser's scene and graph give the reference's maps, crops and graph at its bodies."""
    perception, crop, graph = ref
    scene, g = synth._scene, synth.graph
    for name in ("height", "cls", "walkable", "component"):
        if not np.array_equal(getattr(g, name), getattr(graph, name), equal_nan=name == "height"):
            return False
    cur = synth._current()
    ref_scene = dataclasses.replace(scene, perception=perception, crop=crop)
    x, _ = tick_inputs(scene, cur, num_points=synth.nets.num_points)
    y, _ = tick_inputs(ref_scene, cur, num_points=synth.nets.num_points)
    return all(torch.equal(getattr(x, n), getattr(y, n)) for n in ("sap", "sap_mask", "bep", "bep_mask", "points",
                                                                    "points_mask"))


# -- one batch size -------------------------------------------------------------------
def stage_times(clouds, synth: Synthesiser) -> dict:
    """p50 / p99 (ms, thread CPU and wall) of each stage of ``prepare_scene_stages`` (stage 0: the checks)."""
    wall, cpu = [], []
    for cloud in clouds:
        stages = prepare_scene_stages(cloud, synth._current().t[0], synth.cfg)
        w, c, k = [], [], 0
        while True:
            t, c0 = time.perf_counter(), time.thread_time()
            try:
                next(stages)
                more = True
            except StopIteration:
                more = False
            w.append(time.perf_counter() - t)
            c.append(time.thread_time() - c0)
            k += 1
            if not more:
                break
        wall.append(w)
        cpu.append(c)
    return {f"stage_{k}": {"wall_ms": stats_ms([w[k] for w in wall]), "cpu_ms": stats_ms([c[k] for c in cpu])}
            for k in range(len(wall[0]))}


def bench_batch(B: int, ticks: int, stream, starts, goals, nets, body_model, cfg: SynthesisConfig,
                profile: bool, scene_ticks: int = 1) -> dict:
    cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, scene_ticks=scene_ticks))
    synth = Synthesiser(nets, body_model, cfg, method="demos", seed=0)
    synth.reset(starts[:B], stream.cloud_at(0.0))
    synth.set_goal([tuple(g) for g in goals[:B]])
    timed = TimedJoints(synth.joints_of)
    synth.joints_of = timed
    advance, slice_own = synth._advance_preparation, []      # the thread CPU of each slice of a staged cloud

    def timed_advance(timings):
        c = time.thread_time()
        advance(timings)
        if timings["scene"] > 0:
            slice_own.append(time.thread_time() - c)
    synth._advance_preparation = timed_advance
    x0 = None
    parts = {k: [] for k in PARTS}
    tick_s, nets_alone, ref_s, ingest_ticks = [], [], [], []
    same, cpu_s, clouds, ingest_cpu, nets_cpu = [], [], [], [], []
    first_ms = []
    pending, arrived, to_use, slice_cpu, slice_wall = None, 0, [], {}, {}
    for k in range(-WARMUP, ticks):
        if k < 0:                                               # warm-up: the first tick traces the networks
            t0 = time.perf_counter()
            synth.step()
            first_ms.append((time.perf_counter() - t0) * 1e3)
            continue
        cloud = stream.cloud_at(k / cfg.loop.rate_hz) if k and k % CLOUD_EVERY == 0 else None
        timed.spent = 0.0
        c0 = time.thread_time()
        t0 = time.perf_counter()
        ingest = 0.0
        if cloud is not None:
            synth.update_scene(cloud, k / cfg.loop.rate_hz)
            ingest = time.perf_counter() - t0
            ingest_cpu.append(time.thread_time() - c0)
            if len(clouds) < 10:
                clouds.append(cloud)
        f = synth.step()
        total = time.perf_counter() - t0
        cpu_s.append(time.thread_time() - c0)
        if cloud is not None and scene_ticks > 1:
            pending, arrived = cloud, k
        if pending is not None and f.timings["scene"] > 0:        # a slice of the cloud in preparation
            slice_cpu.setdefault(k - arrived, []).append(cpu_s[-1])
            slice_wall.setdefault(k - arrived, []).append(total)
        tick_s.append(total)
        parts["ingestion"].append(ingest)
        for name in ("scene", "perception", "networks", "blending", "astar"):
            parts[name].append(f.timings[name])
        parts["joints"].append(timed.spent)
        parts["other"].append(total - ingest - sum(f.timings.values()) - timed.spent)
        if cloud is not None:
            ingest_ticks.append(ingest)
        if cloud is not None and scene_ticks == 1 or pending is not None and not synth.preparing:
            in_use = cloud if scene_ticks == 1 else pending    # the cloud the scene in use was made from
            if scene_ticks > 1:
                to_use.append(k - arrived + 1)                   # the tick of arrival counts as the first
                pending = None
            t = time.perf_counter()
            ref = reference_ingestion(in_use, synth)
            ref_s.append(time.perf_counter() - t)
            if len(same) < 5:
                same.append(same_ingestion(synth, ref))
        if x0 is None:
            x0, _ = tick_inputs(synth._scene, synth._current(), f.goal_t, np.tile(f.r6[:1], (B, 1)),
                                num_points=nets.num_points)
        t, c0 = time.perf_counter(), time.thread_time()
        with torch.no_grad():                                   # the networks alone (eager), on fixed inputs
            c = nets.route.encode(x0)
            t_hat, r_hat = nets.route.decode(c)
            nets.pose.sample(x0, c, t_hat, r_hat, torch.Generator().manual_seed(k))
        nets_alone.append(time.perf_counter() - t)
        nets_cpu.append(time.thread_time() - c0)
    out = {"tick_ms": stats_ms(tick_s), "tick_cpu_ms": stats_ms(cpu_s),
           "parts_ms": {k: stats_ms(v) for k, v in parts.items()},
           "ingestion_ticks_ms": stats_ms(ingest_ticks), "other_ticks_ms": stats_ms(
               [t for t, i in zip(tick_s, parts["ingestion"]) if i == 0.0]),
           "networks_alone_ms": stats_ms(nets_alone), "networks_alone_cpu_ms": stats_ms(nets_cpu),
           "ingestion_ticks_cpu_ms": stats_ms(ingest_cpu), "reference_ingestion_ms": stats_ms(ref_s),
           "ingestion_equals_reference": all(same), "checked_clouds": len(same), "warmup_ticks_ms": first_ms,
           "scene_ticks": scene_ticks}
    if scene_ticks > 1:
        out["cloud_to_use_ticks"] = {"min": min(to_use), "max": max(to_use), "n": len(to_use)} if to_use else None
        out["slice_ticks_cpu_ms"] = {str(a + 1): stats_ms(v) for a, v in sorted(slice_cpu.items())}
        out["slice_ticks_ms"] = {str(a + 1): stats_ms(v) for a, v in sorted(slice_wall.items())}
        out["slice_cpu_ms"] = stats_ms(slice_own)             # the slices alone
    out["ratio_tick_p50_to_networks_p50"] = out["tick_ms"]["p50"] / out["networks_alone_ms"]["p50"]
    out["ratio_tick_p99_to_networks_p50"] = out["tick_ms"]["p99"] / out["networks_alone_ms"]["p50"]
    out["ratio_tick_cpu_p50_to_networks_cpu_p50"] = out["tick_cpu_ms"]["p50"] / out["networks_alone_cpu_ms"]["p50"]
    out["ratio_tick_cpu_p99_to_networks_cpu_p50"] = out["tick_cpu_ms"]["p99"] / out["networks_alone_cpu_ms"]["p50"]
    out["ratio_ingestion_to_reference_p50"] = (out["ingestion_ticks_ms"]["p50"]
                                               / out["reference_ingestion_ms"]["p50"])
    if profile:                                                 # after the timed ticks: no profiler overhead in them
        prof = cProfile.Profile()
        for cloud in clouds:
            prof.enable()
            synth.update_scene(cloud)
            prof.disable()
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(20)
        out["ingestion_profile_top20"] = [ln.rstrip() for ln in text.getvalue().splitlines() if ln.strip()]
        out["prepare_stages"] = stage_times(clouds, synth)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--batches", type=int, nargs="+", default=[1, 4])
    ap.add_argument("--ticks", type=int, default=150)
    ap.add_argument("--points", type=int, default=300_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scene-ticks", type=int, nargs="+", default=[1, 3],
                    help="loop.scene_ticks per row: 1 one-shot ingestion (baseline), 3 staged over 3 ticks")
    ap.add_argument("--quick", action="store_true", help="30 ticks, B = 1")
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)       # as the synthesis entry points do
    world, cfg, body_model = WorldConfig.from_config(), SynthesisConfig.from_config(), BodyModel.from_config()
    nets = load_networks()
    ticks, batches = (30, [1]) if a.quick else (a.ticks, a.batches)
    t0 = time.perf_counter()
    stream, starts, goals = room_stream(a.seed, a.points, world, body_model, cfg)
    n_cloud = len(stream.cloud_at(1.0))
    res = {"points": a.points, "cloud_points_at_1s": n_cloud, "ticks": ticks, "cloud_every": CLOUD_EVERY,
           "torch_threads": torch.get_num_threads(), "batches": {}, "staged": {},
           "net_fast_path": getattr(cfg.loop, "net_fast_path", None)}       # None: a tree without the option
    res["load_average_start"] = os.getloadavg()
    rows = []
    for B in batches:
        for n in a.scene_ticks:
            r = bench_batch(B, ticks, stream, starts, goals, nets, body_model, cfg, profile=B == 1 and n == 1,
                            scene_ticks=n)
            res["batches" if n == 1 else "staged"][str(B) if n == 1 else f"{B}/{n}"] = r
            rows.append((f"{B} / {n}", r))
    res["wall_s"] = time.perf_counter() - t0
    res["load_average"] = os.getloadavg()
    print(f"\n{n_cloud} points per cloud, a new one every {CLOUD_EVERY} ticks, {ticks} ticks, 1 thread; ms; "
          f"load average {res['load_average_start'][0]:.2f} -> {res['load_average'][0]:.2f}")
    print("| B / scene_ticks | tick p50 | tick p99 | tick CPU p50/p99 | " + " | ".join(f"{p} p50/p99" for p in PARTS)
          + " | ingestion ticks p50/p99 | ingestion CPU p50 | reference ingestion p50 | networks alone p50 (CPU) "
          "| tick/networks p50 (CPU) |")
    print("|---" * (len(PARTS) + 9) + "|")
    for B, r in rows:
        cells = [f"{r['parts_ms'][p]['p50']:.2f}/{r['parts_ms'][p]['p99']:.2f}" for p in PARTS]
        print(f"| {B} | {r['tick_ms']['p50']:.2f} | {r['tick_ms']['p99']:.2f} | "
              f"{r['tick_cpu_ms']['p50']:.2f}/{r['tick_cpu_ms']['p99']:.2f} | " + " | ".join(cells)
              + f" | {r['ingestion_ticks_ms']['p50']:.2f}/{r['ingestion_ticks_ms']['p99']:.2f}"
              f" | {r['ingestion_ticks_cpu_ms']['p50']:.2f} | {r['reference_ingestion_ms']['p50']:.2f}"
              f" | {r['networks_alone_ms']['p50']:.2f} ({r['networks_alone_cpu_ms']['p50']:.2f})"
              f" | {r['ratio_tick_p50_to_networks_p50']:.2f} ({r['ratio_tick_cpu_p50_to_networks_cpu_p50']:.2f}) |")
    for B, r in rows:
        if "slice_ticks_cpu_ms" in r:
            sl = ", ".join(f"tick {a}: {v['p50']:.2f}/{v['p99']:.2f}" for a, v in r["slice_ticks_cpu_ms"].items())
            print(f"B / scene_ticks {B}: cloud in use at tick {r['cloud_to_use_ticks']} of its arrival; "
                  f"tick CPU p50/p99 by tick of the preparation: {sl}; the slice alone: CPU p50/p99 "
                  f"{r['slice_cpu_ms']['p50']:.2f}/{r['slice_cpu_ms']['p99']:.2f}")
    for B, r in rows:
        if "ingestion_profile_top20" in r:
            print(f"\ncProfile of the ingestion ticks, B / scene_ticks = {B} (top 20 by own time):")
            print("\n".join(r["ingestion_profile_top20"]))
            print("prepare_scene_stages, CPU p50 / p99 per stage (ms): " + ", ".join(
                f"{k} {v['cpu_ms']['p50']:.2f}/{v['cpu_ms']['p99']:.2f}" for k, v in r["prepare_stages"].items()))
    emit_json(res, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
