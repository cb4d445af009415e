"""Benchmark of projection-based local scene perception (SAP + BEP, paper §3.2).

    .venv/bin/python bench/perception.py [--json PATH] [--sizes 100000 300000 1000000] [--quick]

Synthetic scanned rooms (floor, ceiling, four walls with a door, furniture
boxes; uniform by area with 5 mm noise) at 100 k, 300 k and 1 M points.
For each cloud it measures, on one thread:

* ingest: ``SceneCloud`` construction (finiteness, voxel down-sampling,
  grid index) with the configured voxel size and without down-sampling;
  open3d's ``voxel_down_sample`` at the same voxel size for comparison;
* (a) static cloud: per-tick ``perceive`` along a walking path (p50/p95);
* (b) new cloud every tick: ingest + ``perceive`` (p50/p95);
* the radii the K1 / K2 neighbourhoods cover, with and without
  down-sampling (and a voxel-size sweep on the largest cloud);
* a naive baseline in the same run: float64 (N,3) distances, full argsort,
  a per-point Python binning loop; and the speed-up ratios;
* a profile of where per-tick and ingest time goes, and the bytes a tick
  must read.

Numbers come from a shared machine and are noisy (±30 % between runs).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402  (bench/_report.py)
from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive  # noqa: E402
from demos_ros.core.perception.bev import bev_elevation  # noqa: E402
from demos_ros.core.perception.cloud import (  # noqa: E402
    build_grid_index,
    choose_index_cell,
    grid_block_slices,
    voxel_downsample_indices,
)
from demos_ros.core.perception.pblsp import _neighbour_offsets  # noqa: E402
from demos_ros.core.perception.spherical import spherical_depth  # noqa: E402

ROOM = (8.0, 6.0, 2.6)  # x, y, z extent (m)


# --------------------------------------------------------------------------- scenes


def room_faces():
    """Axis-aligned rectangles (origin, edge1, edge2) of a furnished room."""
    X, Y, Z = ROOM
    faces = [
        ((0, 0, 0), (X, 0, 0), (0, Y, 0)),  # floor
        ((0, 0, Z), (X, 0, 0), (0, Y, 0)),  # ceiling
        ((0, 0, 0), (0, Y, 0), (0, 0, Z)),  # wall x = 0
        ((X, 0, 0), (0, Y, 0), (0, 0, Z)),  # wall x = X
        ((0, Y, 0), (X, 0, 0), (0, 0, Z)),  # wall y = Y
        # wall y = 0 with a 1 m door opening at x in [3, 4], 2.1 m high
        ((0, 0, 0), (3, 0, 0), (0, 0, Z)),
        ((4, 0, 0), (X - 4, 0, 0), (0, 0, Z)),
        ((3, 0, 2.1), (1, 0, 0), (0, 0, Z - 2.1)),
    ]
    boxes = [  # (x0, y0, x1, y1, height): table, sofa, bed, shelf, chair
        (2.0, 3.0, 3.2, 3.8, 0.75),
        (5.5, 0.4, 7.6, 1.3, 0.45),
        (5.6, 3.8, 7.6, 5.8, 0.55),
        (0.1, 4.0, 0.5, 5.8, 1.9),
        (2.3, 2.2, 2.8, 2.7, 0.45),
    ]
    for x0, y0, x1, y1, h in boxes:
        faces += [
            ((x0, y0, h), (x1 - x0, 0, 0), (0, y1 - y0, 0)),
            ((x0, y0, 0), (x1 - x0, 0, 0), (0, 0, h)),
            ((x0, y1, 0), (x1 - x0, 0, 0), (0, 0, h)),
            ((x0, y0, 0), (0, y1 - y0, 0), (0, 0, h)),
            ((x1, y0, 0), (0, y1 - y0, 0), (0, 0, h)),
        ]
    return [tuple(np.array(v, float) for v in f) for f in faces]


def room_cloud(n: int, seed: int) -> np.ndarray:
    """(n, 3) float32 scan-like room cloud: uniform by area, 5 mm noise."""
    rng = np.random.default_rng(seed)
    faces = room_faces()
    areas = np.array([np.linalg.norm(np.cross(e1, e2)) for _, e1, e2 in faces])
    counts = rng.multinomial(n, areas / areas.sum())
    parts = []
    for (o, e1, e2), c in zip(faces, counts):
        s, t = rng.random((2, c, 1))
        parts.append(o + s * e1 + t * e2)
    pts = np.concatenate(parts) + rng.normal(0, 0.005, size=(n, 3))
    rng.shuffle(pts)  # scans are not sorted by surface
    return pts.astype(np.float32)


def walking_path(ticks: int) -> tuple[np.ndarray, np.ndarray]:
    """Roots (T, 3) and yaws (T,) of a body walking an ellipse in the room (pelvis 0.9 m)."""
    s = np.linspace(0, 2 * np.pi, ticks, endpoint=False)
    cx, cy = ROOM[0] / 2, ROOM[1] / 2
    x, y = cx + 2.3 * np.cos(s), cy + 1.6 * np.sin(s)
    yaw = np.arctan2(1.6 * np.cos(s), -2.3 * np.sin(s))  # tangent direction
    return np.column_stack([x, y, np.full(ticks, 0.9)]), yaw


# --------------------------------------------------------------------------- naive baseline


def naive_perceive(points: np.ndarray, root, yaw: float, cfg: PerceptionConfig):
    """Straightforward implementation: float64 (N,3) distances, full sort, loop binning."""
    pts = points.astype(np.float64)
    diff = pts - np.asarray(root, float)  # (N, 3)
    dist = np.sqrt((diff**2).sum(axis=1))  # (N,)
    order = np.argsort(dist)
    sap = np.full((cfg.L1, cfg.L2), np.inf)
    for k in order[: cfg.K1]:
        dx, dy, dz = diff[k]
        lon = (math.atan2(dy, dx) - yaw + math.pi) % (2 * math.pi)
        lat = math.atan2(dz, math.hypot(dx, dy)) + math.pi / 2
        i = int(lon / (2 * math.pi / cfg.L1)) % cfg.L1
        j = min(int(lat / (math.pi / cfg.L2)), cfg.L2 - 1)
        sap[i, j] = min(sap[i, j], dist[k])
    bep = np.full((cfg.M, cfg.M), np.inf)
    c, s = math.cos(yaw), math.sin(yaw)
    for k in order[: cfg.K2]:
        dx, dy, dz = diff[k]
        a = math.floor((c * dx + s * dy + cfg.S / 2) / cfg.cell)
        b = math.floor((-s * dx + c * dy + cfg.S / 2) / cfg.cell)
        if 0 <= a < cfg.M and 0 <= b < cfg.M and dz <= cfg.bev_clearance:
            bep[a, b] = min(bep[a, b], max(-dz, 0.0))
    return sap, cfg.C0 - bep


# --------------------------------------------------------------------------- timing helpers


def timed(fn, repeats: int) -> np.ndarray:
    out = np.empty(repeats)
    for r in range(repeats):
        t0 = time.perf_counter()
        fn(r)
        out[r] = time.perf_counter() - t0
    return out * 1e3  # ms


def stats(ms: np.ndarray) -> dict:
    return {"p50_ms": float(np.percentile(ms, 50)), "p95_ms": float(np.percentile(ms, 95)), "n": int(ms.size)}


def profile_tick(cloud: SceneCloud, roots, yaws, cfg) -> dict:
    """Per-tick time split: kNN (block gather + distances + select), offsets/K1 split, SAP, BEP."""
    parts = {"knn_K2": [], "offsets_and_K1": [], "sap": [], "bep": []}
    cand = []
    for root, yaw in zip(roots, yaws):
        t0 = time.perf_counter()
        nb = cloud.knn(root, cfg.K2)
        t1 = time.perf_counter()
        off2, off1, _, _ = _neighbour_offsets(cloud, root, cfg.K1, cfg.K2)  # includes a 2nd kNN
        t2 = time.perf_counter()
        spherical_depth(off1[None], np.array([yaw]), cfg.L1, cfg.L2, cfg.sap_empty_depth)
        t3 = time.perf_counter()
        bev_elevation(off2[None], np.array([yaw]), cfg.S, cfg.M, cfg.C0, cfg.heading_aligned_bev,
                      cfg.bev_camera_offset, cfg.bev_clearance, cfg.bep_empty_depth)
        t4 = time.perf_counter()
        parts["knn_K2"].append(t1 - t0)
        parts["offsets_and_K1"].append((t2 - t1) - (t1 - t0))
        parts["sap"].append(t3 - t2)
        parts["bep"].append(t4 - t3)
        # candidates read by the final block of this query
        R = max(1, math.ceil(nb.radius / cloud.index.cell)) if math.isfinite(nb.radius) else 10**6
        ranges, _ = grid_block_slices(cloud.index, root[0], root[1], R)
        cand.append(sum(e - s for s, e in ranges) if R < 10**6 else len(cloud))
    out = {k: float(np.median(v) * 1e3) for k, v in parts.items()}
    out["candidates_median"] = int(np.median(cand))
    out["bytes_read_per_tick"] = int(np.median(cand)) * 3 * 4 + cfg.K2 * (3 * 8 + 8)
    return out


def profile_ingest(pts: np.ndarray, cfg: PerceptionConfig, repeats: int) -> dict:
    """Ingest split: SoA copy, bounds/finiteness, voxel down-sampling, grid index, gathers."""
    t = {"soa_copy": [], "bounds": [], "voxel": [], "index": [], "gathers": []}
    for _ in range(repeats):
        t0 = time.perf_counter()
        x, y, z = (np.ascontiguousarray(pts[:, i]) for i in range(3))
        t1 = time.perf_counter()
        _ = [(a.min(), a.max()) for a in (x, y, z)]
        t2 = time.perf_counter()
        idx = voxel_downsample_indices(x, y, z, cfg.voxel_size, cfg.voxel_dense_max_cells) if cfg.voxel_size else None
        t3 = time.perf_counter()
        if idx is not None:
            x, y, z = x[idx], y[idx], z[idx]
        t4 = time.perf_counter()
        area = (float(x.max()) - float(x.min())) * (float(y.max()) - float(y.min()))
        _, order = build_grid_index(x, y, choose_index_cell(len(x), area, cfg.K2))
        t5 = time.perf_counter()
        x, y, z = x[order], y[order], z[order]
        t6 = time.perf_counter()
        for k, v in zip(t, (t1 - t0, t2 - t1, t3 - t2, t5 - t4, (t4 - t3) + (t6 - t5))):
            t[k].append(v)
    return {k: float(np.median(v) * 1e3) for k, v in t.items()}


def open3d_voxel_ms(pts: np.ndarray, voxel: float, repeats: int):
    try:
        import open3d as o3d
    except Exception as exc:  # noqa: BLE001 - optional comparison only
        return f"open3d unavailable: {exc}"

    def run(_):
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
        pc.voxel_down_sample(voxel)

    return stats(timed(run, repeats))


# --------------------------------------------------------------------------- main


def bench_size(n: int, cfg: PerceptionConfig, args) -> dict:
    raw_cfg = PerceptionConfig(**{**cfg.__dict__, "voxel_size": 0.0})
    clouds = [room_cloud(n, seed) for seed in (1, 2)]  # alternate two scans for "new cloud"
    pts = clouds[0]
    roots, yaws = walking_path(args.ticks)
    res = {"n_points": n}

    # ingest
    res["ingest_voxel"] = stats(timed(lambda r: SceneCloud.from_points(clouds[r % 2], cfg), args.ingest_repeats))
    res["ingest_raw"] = stats(timed(lambda r: SceneCloud.from_points(clouds[r % 2], raw_cfg), max(3, args.ingest_repeats // 3)))
    res["open3d_voxel_down_sample"] = open3d_voxel_ms(pts, cfg.voxel_size, 3)
    res["ingest_profile_ms"] = profile_ingest(pts, cfg, 5)

    cloud = SceneCloud.from_points(pts, cfg)
    raw = SceneCloud.from_points(pts, raw_cfg)
    res["kept_points"] = len(cloud)
    res["index_cell_m"] = cloud.index.cell

    # (a) static cloud, per tick
    T = len(yaws)
    perceive(cloud, roots[0], yaws[0])  # warm-up
    res["tick_static_voxel"] = stats(timed(lambda r: perceive(cloud, roots[r % T], yaws[r % T]), T))
    res["tick_static_raw"] = stats(timed(lambda r: perceive(raw, roots[r % T], yaws[r % T]), T))
    res["tick_profile_voxel_ms"] = profile_tick(cloud, roots[:50], yaws[:50], cfg)
    res["tick_profile_raw_ms"] = profile_tick(raw, roots[:50], yaws[:50], raw_cfg)

    # (b) new cloud every tick: ingest + query
    def new_cloud_tick(r):
        c = SceneCloud.from_points(clouds[r % 2], cfg)
        perceive(c, roots[r % T], yaws[r % T])

    res["tick_new_cloud_voxel"] = stats(timed(new_cloud_tick, args.ingest_repeats))

    # radii actually covered
    pv = [perceive(cloud, r, y) for r, y in zip(roots[::10], yaws[::10])]
    pr = [perceive(raw, r, y) for r, y in zip(roots[::10], yaws[::10])]
    res["radius_K1_voxel_m"] = float(np.median([p.r1 for p in pv]))
    res["radius_K2_voxel_m"] = float(np.median([p.r2 for p in pv]))
    res["radius_K1_raw_m"] = float(np.median([p.r1 for p in pr]))
    res["radius_K2_raw_m"] = float(np.median([p.r2 for p in pr]))
    res["bep_observed_fraction_voxel"] = float(np.mean([p.bep_mask.mean() for p in pv]))
    res["bep_observed_fraction_raw"] = float(np.mean([p.bep_mask.mean() for p in pr]))

    # naive baseline, same input cloud (raw points), fewer repeats
    res["naive_tick"] = stats(timed(lambda r: naive_perceive(pts, roots[r], yaws[r], cfg), args.naive_repeats))
    naive = res["naive_tick"]["p50_ms"]
    res["speedup_vs_naive_static_voxel"] = naive / res["tick_static_voxel"]["p50_ms"]
    res["speedup_vs_naive_static_raw"] = naive / res["tick_static_raw"]["p50_ms"]
    res["speedup_vs_naive_new_cloud_voxel"] = naive / res["tick_new_cloud_voxel"]["p50_ms"]
    # the naive per-tick must at least read N float64 xyz points
    res["naive_bytes_read_per_tick"] = n * 3 * 8
    return res


def voxel_sweep(n: int, cfg: PerceptionConfig, voxels) -> list[dict]:
    pts = room_cloud(n, 1)
    roots, yaws = walking_path(40)
    rows = []
    for v in voxels:
        c = SceneCloud.from_points(pts, PerceptionConfig(**{**cfg.__dict__, "voxel_size": v}))
        ps = [perceive(c, r, y) for r, y in zip(roots, yaws)]
        rows.append({
            "voxel_m": v, "kept_points": len(c),
            "radius_K1_m": float(np.median([p.r1 for p in ps])),
            "radius_K2_m": float(np.median([p.r2 for p in ps])),
            "bep_observed_fraction": float(np.mean([p.bep_mask.mean() for p in ps])),
        })
    return rows


TARGETS = {  # (key, size, limit, kind)
    "static p50 <= 1.5 ms at 1M": ("tick_static_voxel", 1_000_000, 1.5),
    "new cloud p50 <= 10 ms at 300k": ("tick_new_cloud_voxel", 300_000, 10.0),
    "new cloud p50 <= 30 ms at 1M": ("tick_new_cloud_voxel", 1_000_000, 30.0),
}


def print_report(out: dict) -> None:
    cfg = out["config"]
    print(f"\nPBLSP benchmark (1 thread; K1={cfg['K1']}, K2={cfg['K2']}, voxel={cfg['voxel_size']} m; "
          "shared noisy machine, +-30 %)\n")
    hdr = ("points", "kept", "ingest vox p50/p95", "ingest raw p50", "o3d voxel p50",
           "tick static vox p50/p95", "tick static raw p50/p95", "new cloud p50/p95",
           "naive p50", "x naive (vox/raw)")
    print(" | ".join(hdr))
    print(" | ".join("---" for _ in hdr))
    for r in out["sizes"]:
        o3d = r["open3d_voxel_down_sample"]
        o3d_s = f"{o3d['p50_ms']:.1f}" if isinstance(o3d, dict) else "n/a"
        print(" | ".join([
            f"{r['n_points']:,}", f"{r['kept_points']:,}",
            f"{r['ingest_voxel']['p50_ms']:.1f} / {r['ingest_voxel']['p95_ms']:.1f} ms",
            f"{r['ingest_raw']['p50_ms']:.1f} ms", f"{o3d_s} ms",
            f"{r['tick_static_voxel']['p50_ms']:.2f} / {r['tick_static_voxel']['p95_ms']:.2f} ms",
            f"{r['tick_static_raw']['p50_ms']:.2f} / {r['tick_static_raw']['p95_ms']:.2f} ms",
            f"{r['tick_new_cloud_voxel']['p50_ms']:.1f} / {r['tick_new_cloud_voxel']['p95_ms']:.1f} ms",
            f"{r['naive_tick']['p50_ms']:.0f} ms",
            f"{r['speedup_vs_naive_static_voxel']:.0f}x / {r['speedup_vs_naive_static_raw']:.0f}x",
        ]))
    print("\nCovered radii (median over the path; the BEV square needs r(K2) >= S/2 = "
          f"{cfg['S'] / 2:.2f} m for its inscribed disc)")
    print("points | r(K1) vox | r(K2) vox | BEV seen vox | r(K1) raw | r(K2) raw | BEV seen raw")
    print("--- | --- | --- | --- | --- | --- | ---")
    for r in out["sizes"]:
        print(f"{r['n_points']:,} | {r['radius_K1_voxel_m']:.2f} m | {r['radius_K2_voxel_m']:.2f} m | "
              f"{r['bep_observed_fraction_voxel']:.0%} | {r['radius_K1_raw_m']:.2f} m | "
              f"{r['radius_K2_raw_m']:.2f} m | {r['bep_observed_fraction_raw']:.0%}")
    if out.get("voxel_sweep"):
        print(f"\nVoxel-size sweep at {out['voxel_sweep_points']:,} points")
        print("voxel | kept | r(K1) | r(K2) | BEV seen")
        print("--- | --- | --- | --- | ---")
        for r in out["voxel_sweep"]:
            print(f"{r['voxel_m']:.2f} m | {r['kept_points']:,} | {r['radius_K1_m']:.2f} m | "
                  f"{r['radius_K2_m']:.2f} m | {r['bep_observed_fraction']:.0%}")
    print("\nProfile (median ms): per tick = knn_K2 + offsets_and_K1 + sap + bep; ingest parts")
    for r in out["sizes"]:
        for key in ("tick_profile_voxel_ms", "tick_profile_raw_ms", "ingest_profile_ms"):
            prof = ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v:,}" for k, v in r[key].items())
            print(f"  {r['n_points']:,} {key}: {prof}")
        print(f"  {r['n_points']:,} naive bytes read per tick: {r['naive_bytes_read_per_tick']:,}")
    print("\nTargets")
    for name, verdict in out["targets"].items():
        print(f"  {name}: {verdict}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="also write the JSON result here")
    ap.add_argument("--sizes", type=int, nargs="+", default=[100_000, 300_000, 1_000_000])
    ap.add_argument("--ticks", type=int, default=300, help="static-cloud ticks per size")
    ap.add_argument("--ingest-repeats", type=int, default=30)
    ap.add_argument("--naive-repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.ticks, args.ingest_repeats, args.naive_repeats = 40, 6, 2
    cfg = PerceptionConfig.from_config()
    out = {"config": dict(cfg.__dict__), "threads": 1, "numpy": np.__version__, "sizes": []}
    for n in args.sizes:
        print(f"benchmarking {n:,} points ...", file=sys.stderr, flush=True)
        out["sizes"].append(bench_size(n, cfg, args))
    big = max(args.sizes)
    out["voxel_sweep_points"] = big
    out["voxel_sweep"] = voxel_sweep(big, cfg, [0.0, 0.03, 0.05, 0.07, 0.1])
    by_n = {r["n_points"]: r for r in out["sizes"]}
    targets = {}
    for name, (key, n, limit) in TARGETS.items():
        if n in by_n:
            v = by_n[n][key]["p50_ms"]
            targets[name] = f"{'MET' if v <= limit else 'MISSED'} ({v:.2f} ms)"
    if 1_000_000 in by_n:
        s = by_n[1_000_000]["speedup_vs_naive_static_voxel"]
        s_raw = by_n[1_000_000]["speedup_vs_naive_static_raw"]
        targets[">= 20x faster than naive at 1M"] = (
            f"{'MET' if s >= 20 else 'MISSED'} ({s:.0f}x configured, {s_raw:.0f}x on the raw cloud)")
    out["targets"] = targets
    print_report(out)
    emit_json(out, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
