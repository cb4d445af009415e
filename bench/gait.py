"""Benchmark of the procedural walk against human gait figures (issue "Step 9", MOTION_FACTS).

Straight walks on a flat floor at each requested speed and body shape (the
first shape coefficient beta_0 = 0, +2, -2), each shape a walker of its own
seeded style (the same at every speed) (:func:`demos_ros.core.procedural.style.sample_style`, as the
generator draws them), measured by :mod:`demos_ros.core.eval.gait` on the
SMPL-X joints of the body model.  Every measure is printed beside its target
with a pass/fail column.  Baseline in the same run: the same walks by the
neutral walker (no style: clockwork strides), and the ratio of each target's
worst value to it.  ``--before PATH``: also compare with the JSON of an earlier
run (e.g. of the generator before a change).

    .venv/bin/python bench/gait.py [--speeds 0.8,1.0,1.2,1.4,1.6] [--betas 0,2,-2]
                                   [--length 24] [--no-baseline] [--before old.json] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._report import emit_json  # noqa: E402
from demos_ros.core.body.model import BodyModel  # noqa: E402
from demos_ros.core.body.parts import part_vertex_ids  # noqa: E402
from demos_ros.core.body.sequence import forward_frames  # noqa: E402
from demos_ros.core.constants import NUM_HAND_PCA  # noqa: E402
from demos_ros.core.eval.gait import measure_gait  # noqa: E402
from demos_ros.core.eval.upper_body import upper_body_figures  # noqa: E402
from demos_ros.core.procedural.config import MotionConfig  # noqa: E402
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose  # noqa: E402
from demos_ros.core.procedural.skeleton import Skeleton  # noqa: E402
from demos_ros.core.procedural.stand import stand_at  # noqa: E402
from demos_ros.core.procedural.style import GaitStyle, sample_style  # noqa: E402
from demos_ros.core.procedural.walk import walk_track  # noqa: E402

#: (measure, low, high, speeds it applies to (None: all)) -- the issue's targets
TARGETS = [
    ("knee_heel_strike", None, 10.0, None),
    ("knee_loading_peak", 10.0, 25.0, None),
    ("knee_loading_peak_pct", 8.0, 20.0, None),
    ("knee_midstance_min", None, 8.0, None),
    ("knee_swing_peak", 58.0, 70.0, None),
    ("knee_swing_peak_pct", 68.0, 78.0, None),
    ("knee_reextension", None, 3.0, None),
    ("heel_rise_toe_off", 60.0, None, None),
    ("toe_lift_heel_strike", 20.0, None, None),
    ("ankle_jerk_p95", None, 900.0, (1.0, 1.4)),
    ("stride_time_cv", 1.5, 4.0, None),
    ("speed_error_pct", -3.0, 3.0, None),
    # upper body (demos_ros.core.eval.upper_body, the same walks)
    ("rotation_correlation", None, -1e-9, None),        # pelvis and shoulder line counter-rotate
    ("elbow_range_deg", 12.0, None, None),
    ("wrist_swing_m", 0.3, 0.45, (1.2, 1.4)),           # fore-aft wrist swing, norm at 1.3 m/s
]
SHOWN = ["shoulder_rotation_deg", "pelvis_rotation_deg", "cadence", "stride_length", "stance_pct", "knee_at_90", "ankle_swing_minus_loading", "ankle_range",
         "hip_flexion_peak", "toe_jerk_p95", "knee_jerk_p95", "knee_peak_lr_diff", "knee_peak_stride_sd", "sway"]


def walk_joints(model: BodyModel, parts, cfg: MotionConfig, beta0: float, speed: float, length: float,
                style: GaitStyle | None) -> np.ndarray:
    """(T, 55, 3) SMPL-X joints of a straight walk along +x by a walker of ``style``."""
    betas = np.zeros(model.num_betas)
    betas[0] = beta0
    sk = Skeleton.from_model(model, betas, parts)
    n = int(length / 0.1) + 1
    xy = np.stack([np.linspace(0.0, length, n), np.zeros(n)], -1)
    track, _ = walk_track(sk, cfg, stand_at(sk, (0.0, 0.0), 0.0, 0.0), xy, np.zeros(n), speed, style=style)
    local, _ = solve_track(track, sk)
    pose = to_smplx_body_pose(local)
    T = len(track)
    out = forward_frames(model, track.t, track.R, sk.betas, pose, np.zeros((T, 2, NUM_HAND_PCA)),
                         vertices=False)
    return out["joints"].astype(np.float64)


def run(model, parts, cfg, speeds, betas, length, seed, styled: bool = True) -> list[dict]:
    rows = []
    for i, b in enumerate(betas):
        for k, v in enumerate(speeds):
            style = sample_style(cfg, np.random.default_rng([seed, i])) if styled else None   # one walker per shape
            joints = walk_joints(model, parts, cfg, b, v, length, style)
            m = measure_gait(joints, 0.0, trim=2).as_dict()
            m["speed_error_pct"] = 100.0 * (m["speed"] / v - 1.0)
            upper = {k: val for k, val in upper_body_figures(joints).items() if k not in ("speed", "moving_frames")}
            rows.append({"beta0": b, "requested": v, **m, **upper})
    return rows


def verdict(rows: list[dict], targets=TARGETS) -> dict:
    """measure -> (worst value over the rows it applies to, pass)."""
    out = {}
    for name, lo, hi, band in targets:
        vals = [r[name] for r in rows if band is None or band[0] - 1e-9 <= r["requested"] <= band[1] + 1e-9]
        if not vals:                                  # no walk at the speeds this target applies to
            continue
        ok = all((lo is None or x >= lo) and (hi is None or x <= hi) for x in vals)
        worst = min(vals) if hi is None else max(vals) if lo is None else \
            max(vals, key=lambda x: max(lo - x, x - hi))
        out[name] = {"low": lo, "high": hi, "worst": worst, "min": min(vals), "max": max(vals), "pass": ok}
    sways = {}
    for r in rows:
        sways.setdefault(r["beta0"], []).append((r["requested"], r["sway"]))
    # slow walkers sway more (≈ 7 cm at 0.7 m/s, ≈ 4 cm at 1.6 m/s): slowest / fastest >= 1.25
    ratio = min(sorted(v)[0][1] / sorted(v)[-1][1] for v in sways.values())
    allsw = [r["sway"] for r in rows]
    out["sway slowest/fastest >= 1.25, 0.025-0.075 m"] = {
        "low": 0.025, "high": 0.075, "worst": ratio, "min": min(allsw), "max": max(allsw),
        "pass": bool(ratio >= 1.25 and min(allsw) >= 0.025 and max(allsw) <= 0.075)}
    return out


def fmt(x) -> str:
    return "-" if x is None else f"{x:.3g}" if abs(x) < 10 else f"{x:.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", default="0.8,1.0,1.2,1.4,1.6")
    ap.add_argument("--betas", default="0,2,-2", help="values of the first shape coefficient")
    ap.add_argument("--length", type=float, default=24.0, help="m, straight path length")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--before", default=None, help="JSON of an earlier run to compare with")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    speeds = [float(s) for s in args.speeds.split(",")]
    betas = [float(b) for b in args.betas.split(",")]
    model = BodyModel.from_config()
    parts = part_vertex_ids(model)
    t0 = time.perf_counter()
    cfg = MotionConfig.from_config()
    rows = run(model, parts, cfg, speeds, betas, args.length, args.seed)
    elapsed = time.perf_counter() - t0
    base = None if args.no_baseline else run(model, parts, cfg, speeds, betas, args.length, args.seed, styled=False)
    before = None
    if args.before:
        before_rows = json.loads(Path(args.before).read_text())["rows"]
        keep = {(r["beta0"], r["requested"]) for r in rows}
        kept = [r for r in before_rows if (r["beta0"], r["requested"]) in keep]
        before = verdict(kept, [t for t in TARGETS if t[0] in kept[0]] if kept else TARGETS)
    cols = [t[0] for t in TARGETS] + SHOWN
    print("per walk (beta0, requested m/s):")
    print(f"{'measure':28s}" + "".join(f"{r['beta0']:+.0f}/{r['requested']:.1f}".rjust(8) for r in rows))
    for c in cols:
        print(f"{c:28s}" + "".join(fmt(r[c]).rjust(8) for r in rows))
    ver = verdict(rows)
    bver = verdict(base) if base else None
    print(f"\ntargets (beta0 = {args.betas}; {args.speeds} m/s); baseline: the neutral walker"
          + ("" if before is None else f"; before: {args.before}"))
    head = f"{'measure':42s} {'target':>12s} {'min':>8s} {'max':>8s} {'pass':>5s}"
    for tag, other in (("base", bver), ("before", before)):
        if other:
            head += f" {tag + ' min':>11s} {tag + ' max':>11s} {tag:>6s} {'ratio':>6s}"
    print(head)
    for name, v in ver.items():
        tgt = f"{fmt(v['low'])}..{fmt(v['high'])}"
        line = f"{name:42s} {tgt:>12s} {fmt(v['min']):>8s} {fmt(v['max']):>8s} {'yes' if v['pass'] else 'NO':>5s}"
        for other in (bver, before):
            if other and name in other:
                b = other[name]
                ratio = (v["worst"] / b["worst"]) if v["worst"] is not None and b["worst"] else None
                line += f" {fmt(b['min']):>11s} {fmt(b['max']):>11s} {'yes' if b['pass'] else 'NO':>6s} {fmt(ratio):>6s}"
        print(line)
    print(f"\n{len(rows)} walks of {args.length} m in {elapsed:.1f} s (shared 2-core machine)")
    emit_json({"rows": rows, "targets": ver, "baseline_rows": base, "baseline_targets": bver,
               "baseline": "neutral walker (no style)", "before_targets": before, "elapsed_s": elapsed}, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
