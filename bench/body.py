"""Benchmark of the SMPL-X body layer and the anchor-state annotation (paper section 3.1).

    .venv/bin/python bench/body.py [--json PATH] [--quick]

On one thread, with the configured model (the procedural stand-in unless
``config/body_model.yaml`` names real SMPL-X files):

* first-use costs: building the stand-in arrays, loading one smplx layer;
* forward time of ``BodyModel.forward`` (6-D root orientation, 21x3 body
  pose, hand PCA -> world joints and vertices) at batch 1 and batch 60,
  median and p95 over repeats;
* baseline in the same run: the raw ``smplx.SMPLX`` forward with the same
  pose (SMPL-X frame, no parameter conversion, no world mapping) and the
  overhead ratio of the world-frame layer over it;
* a profile of one batch-60 forward (where the time goes, torch operators);
* the annotation time of a 60-frame stepping-in-place sequence with
  ``demos_ros.core.states.annotation.annotate`` (floor point cloud scene,
  anchor parts from ``demos_ros.core.body.parts``), split into the scene
  distance queries and the rest.

Numbers come from a shared 2-core machine and are noisy (+-30 % between runs).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

from _report import emit_json  # noqa: E402  (bench/_report.py)
from demos_ros.core import rotations  # noqa: E402
from demos_ros.core.body import joints as J  # noqa: E402
from demos_ros.core.body import standin  # noqa: E402
from demos_ros.core.constants import FPS  # noqa: E402
from demos_ros.core.body.model import BodyModel, BodyModelConfig, BodyParams  # noqa: E402
from demos_ros.core.body.parts import part_vertex_ids  # noqa: E402

torch.set_num_threads(1)


def _stats(times_s: list[float]) -> dict[str, float]:
    a = np.asarray(times_s) * 1e3
    return {"p50_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)),
            "min_ms": float(a.min()), "n": int(len(a))}


def _timeit(fn, repeats: int, warmup: int = 2) -> dict[str, float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return _stats(out)


def stepping_params(model: BodyModel, T: int, fps: float = FPS) -> BodyParams:
    """Stepping in place (1.1 s stride): each foot lifts in turn while the other
    stays planted, arms lowered from the T-pose; the pelvis stays put."""
    t = np.arange(T) / fps
    phase = 2 * np.pi * t / 1.1
    lift_l = np.clip(np.sin(phase), 0, None) ** 2                # (T,) left swing
    lift_r = np.clip(-np.sin(phase), 0, None) ** 2               # (T,) right swing
    pose = np.zeros((T, J.NUM_BODY_JOINTS, 3))                    # (T, 21, 3) joints 1..21
    row = {n: J.JOINT_INDEX[n] - 1 for n in J.JOINT_NAMES[1:22]}
    pose[:, row["left_hip"], 0] = -0.6 * lift_l                   # hip flexion
    pose[:, row["right_hip"], 0] = -0.6 * lift_r
    pose[:, row["left_knee"], 0] = 1.2 * lift_l                   # knee flexion
    pose[:, row["right_knee"], 0] = 1.2 * lift_r
    pose[:, row["left_shoulder"], 2] = -1.2                       # arms down
    pose[:, row["right_shoulder"], 2] = 1.2
    h = model.rest_pelvis_height()
    root = np.tile([0.0, 0.0, h], (T, 1))
    r6 = rotations.matrix_to_rot6d(np.broadcast_to(np.eye(3), (T, 3, 3)).copy())
    return BodyParams(t=torch.as_tensor(root, dtype=torch.float32),
                      r=torch.as_tensor(r6, dtype=torch.float32),
                      betas=torch.zeros(T, model.num_betas),
                      body_pose=torch.as_tensor(pose, dtype=torch.float32),
                      hand_pose=torch.zeros(T, 2, model.num_hand_pca))


def bench_forward(model: BodyModel, B: int, repeats: int) -> dict:
    p = stepping_params(model, B)
    body_pose = p.body_pose.reshape(B, -1)
    hand_aa = model.hand_pca_to_axis_angle(p.hand_pose).reshape(B, 2, -1)
    layer = model.layer(B)
    zeros3 = torch.zeros(B, 3)

    def ours():
        with torch.no_grad():
            model.forward(p)

    def raw():  # baseline: smplx itself, SMPL-X frame, inputs already in its format
        with torch.no_grad():
            layer(betas=p.betas, global_orient=zeros3, body_pose=body_pose,
                  left_hand_pose=hand_aa[:, 0], right_hand_pose=hand_aa[:, 1], transl=zeros3,
                  expression=torch.zeros(B, 10), jaw_pose=zeros3, leye_pose=zeros3,
                  reye_pose=zeros3)

    for fn in (ours, raw, ours, raw):  # warm-up
        fn()
    t_ours, t_raw = [], []
    for _ in range(repeats):  # interleaved, so that load changes hit both alike
        for fn, acc in ((ours, t_ours), (raw, t_raw)):
            t0 = time.perf_counter()
            fn()
            acc.append(time.perf_counter() - t0)
    res = {"body_layer": _stats(t_ours), "raw_smplx": _stats(t_raw)}
    res["overhead_ratio"] = res["body_layer"]["p50_ms"] / res["raw_smplx"]["p50_ms"]
    res["per_body_ms"] = res["body_layer"]["p50_ms"] / B
    return res


def profile_forward(model: BodyModel, B: int, top: int = 8) -> list[dict]:
    p = stepping_params(model, B)
    with torch.no_grad():
        model.forward(p)
        with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
            for _ in range(3):
                model.forward(p)
    rows = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in rows) or 1.0
    return [{"op": e.key, "self_ms_per_forward": e.self_cpu_time_total / 3e3,
             "share": e.self_cpu_time_total / total, "calls_per_forward": e.count / 3}
            for e in rows[:top]]


def bench_annotation(model: BodyModel, T: int, repeats: int) -> dict:
    try:
        from demos_ros.core.states.annotation import AnnotationConfig, annotate
        from demos_ros.core.states.scene_distance import point_cloud_distance
    except ImportError as exc:  # the annotation module is optional for this benchmark
        return {"skipped": f"demos_ros.core.states not importable: {exc}"}
    with torch.no_grad():
        V = model.forward(stepping_params(model, T)).vertices.numpy().astype(np.float64)
    gx, gy = np.meshgrid(np.arange(-1.0, 4.0, 0.02), np.arange(-1.5, 1.5, 0.02), indexing="ij")
    floor = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    parts = part_vertex_ids(model)
    cfg = AnnotationConfig.from_config()
    try:  # the tree may stop searching at the contact threshold
        dist = point_cloud_distance(floor, max_distance=2 * cfg.contact_distance)
    except TypeError:
        dist = point_cloud_distance(floor)
    spent = []

    def timed_dist(q):
        t0 = time.perf_counter()
        d = dist(q)
        spent.append(time.perf_counter() - t0)
        return d

    res = _timeit(lambda: annotate(V, timed_dist, parts, cfg, 30.0), repeats)
    ann = annotate(V, dist, parts, cfg, 30.0)
    dist_ms = float(np.median(spent)) * 1e3
    n_query = sum(len(parts[k]) for k in ("left_foot", "right_foot", "gluteus", "back")) * T
    states, counts = np.unique(np.asarray(ann.states), return_counts=True)
    return {"annotate": res, "scene_distance_p50_ms": dist_ms,
            "rest_p50_ms": res["p50_ms"] - dist_ms, "frames": T, "scene_points": len(floor),
            "queried_vertices": int(n_query),
            "state_counts": {str(int(s)): int(c) for s, c in zip(states, counts)}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, help="also write the JSON result here")
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    reps1, reps60, reps_ann = (10, 4, 3) if args.quick else (60, 15, 10)

    out: dict = {"torch_threads": torch.get_num_threads(), "machine_note":
                 "shared 2-core machine; expect +-30 % between runs"}
    t0 = time.perf_counter()
    standin.build_standin("neutral")
    out["standin_build_s"] = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        standin.write_standin(tmp, ["neutral"])
        out["standin_build_and_write_s"] = time.perf_counter() - t0
    cfg = BodyModelConfig.from_config()
    t0 = time.perf_counter()
    model = BodyModel.build(cfg)
    out["model_load_s"] = time.perf_counter() - t0
    out["model_file"] = str(model.model_file)
    out["is_standin"] = model.is_standin
    t0 = time.perf_counter()
    model.layer(60)
    out["layer_create_batch60_s"] = time.perf_counter() - t0

    out["forward"] = {str(B): bench_forward(model, B, r) for B, r in ((1, reps1), (60, reps60))}
    out["profile_batch60"] = profile_forward(model, 60)
    out["annotation_60_frames"] = bench_annotation(model, 60, reps_ann)

    print(f"body model: {out['model_file']} (stand-in: {out['is_standin']}), 1 torch thread")
    print(f"first use: stand-in build {out['standin_build_s']:.2f} s, build+write "
          f"{out['standin_build_and_write_s']:.2f} s, model load {out['model_load_s']:.2f} s, "
          f"batch-60 layer {out['layer_create_batch60_s']:.2f} s")
    print()
    print("| forward | batch | p50 ms | p95 ms | per body ms | raw smplx p50 ms | overhead |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for B, r in out["forward"].items():
        print(f"| world body layer | {B} | {r['body_layer']['p50_ms']:.2f} | "
              f"{r['body_layer']['p95_ms']:.2f} | {r['per_body_ms']:.2f} | "
              f"{r['raw_smplx']['p50_ms']:.2f} | x{r['overhead_ratio']:.2f} |")
    print()
    print("profile, batch-60 forward (self CPU time per forward; in smplx.lbs aten::bmm is the "
          "skinning W @ A and the per-vertex 4x4 apply, aten::mm the pose-corrective posedirs "
          "product, zero-valued but still computed for the stand-in):")
    for row in out["profile_batch60"]:
        print(f"  {row['op']:<28} {row['self_ms_per_forward']:8.2f} ms  {100 * row['share']:5.1f} %")
    a = out["annotation_60_frames"]
    print()
    if "skipped" in a:
        print(f"annotation: {a['skipped']}")
    else:
        print(f"annotation of {a['frames']} frames ({a['queried_vertices']} part vertices vs "
              f"{a['scene_points']} floor points): p50 {a['annotate']['p50_ms']:.1f} ms, "
              f"p95 {a['annotate']['p95_ms']:.1f} ms; scene distance {a['scene_distance_p50_ms']:.1f} ms, "
              f"rest {a['rest_p50_ms']:.1f} ms; states {a['state_counts']}")
    emit_json(out, args.json)


if __name__ == "__main__":
    main()
