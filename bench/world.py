"""Benchmark of the procedural motion generator: measured motion quality and speed.

Generates a small set of motions (programs walk / sit / lie) over several
procedural rooms, measures each with the body model and the scene SDF
(demos_ros.core.procedural.quality) and prints a table plus a JSON object
(also written to ``--json PATH``).  Baseline in the same run: the body-model
forward pass alone over the same frames, so the generator's own cost is
reported as a ratio to it.  Timings are from a shared 2-core machine: noisy.
The walk segments are also measured as travel (demos_ros.core.eval.travel:
facing against the direction of travel, pelvis heading change per frame,
horizontal acceleration, head jerk), in their own table and ``walk_*`` keys.

    .venv/bin/python bench/world.py [--scenes 3] [--programs walk,sit,lie] [--kinds room,street]
                                    [--speed 1.6] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from demos_ros.core.body.sequence import forward_record  # noqa: E402
from demos_ros.core.eval.travel import travel_figures  # noqa: E402
from demos_ros.core.procedural.generator import MotionGenerationError, MotionGenerator, SceneContext  # noqa: E402
from demos_ros.core.procedural.quality import measure, summarize  # noqa: E402
from demos_ros.core.world.layout import generate_scene  # noqa: E402


#: planned-walk targets (issue Step 9): name -> (figure key of walk_summary without "_worst", upper bound)
WALK_TARGETS = {"walk facing error < 30 deg above 0.3 m/s": ("walk_facing_error_max_deg", 30.0),
                "walk heading change <= 10 deg/frame": ("walk_heading_change_max_deg", 10.0)}


def planned_walk_figures(rec, joints) -> dict:
    """Travel figures (:func:`demos_ros.core.eval.travel.travel_figures`) of a motion's walk
    segments (each with 3 frames of its neighbours), worst over the segments, keys ``walk_*``;
    empty when the motion has no walk."""
    per = [travel_figures(joints[max(0, a - 3):a + n + 3]) for name, a, n in rec.labels.segments
           if name == "walk" and n >= 4]
    if not per:
        return {}
    return {f"walk_{k}": max(f[k] for f in per) for k in per[0]}


def walk_summary(rows: list[dict]) -> dict:
    """Worst planned-walk figures over the rows (keys ``walk_*_worst``) and the head-jerk median."""
    walks = [r for r in rows if "walk_facing_error_max_deg" in r]
    if not walks:
        return {}
    keys = [k for k in walks[0] if k.startswith("walk_") and k != "walk_moving_frames"]
    out = {f"{k}_worst": max(r[k] for r in walks) for k in keys}
    out["walk_head_jerk_p99_median"] = float(sorted(r["walk_head_jerk_p99"] for r in walks)[len(walks) // 2])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--programs", default="walk,sit,lie")
    ap.add_argument("--kinds", default="room", help="scene kinds, cycled over the scenes (room,street,hall)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    ap.add_argument("--speed", type=float, default=None,
                    help="walk every motion at this speed (m/s) instead of sampling speed_range")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    speed = {} if args.speed is None else {"speed_range": (args.speed, args.speed)}
    gen = MotionGenerator.from_config(**speed)
    rows, quals = [], []
    prof = {"scene_context_s": 0.0, "generate_s": 0.0, "forward_s": 0.0, "measure_s": 0.0}
    frames_total = 0
    for k in range(args.scenes):
        t0 = time.perf_counter()
        kinds = args.kinds.split(",")
        ctx = SceneContext.build(generate_scene(args.seed + k, kinds[k % len(kinds)]))
        prof["scene_context_s"] += time.perf_counter() - t0
        for program in args.programs.split(","):
            t0 = time.perf_counter()
            try:
                rec = gen.generate(ctx, args.seed * 100 + k, program)
            except MotionGenerationError as exc:
                rows.append({"scene": ctx.scene.scene_id, "program": program, "error": str(exc)})
                continue
            t1 = time.perf_counter()
            fw = forward_record(gen.model, rec)
            t2 = time.perf_counter()
            q = measure(rec, fw["joints"], fw["vertices"], ctx.distance, gen.parts)
            t3 = time.perf_counter()
            walk = planned_walk_figures(rec, fw["joints"])
            prof["generate_s"] += t1 - t0
            prof["forward_s"] += t2 - t1
            prof["measure_s"] += t3 - t2
            frames_total += len(rec)
            quals.append(q)
            rows.append({"scene": ctx.scene.scene_id, "program": program, "frames": len(rec),
                         "generate_s": t1 - t0, "forward_s": t2 - t1, **q.as_dict(), **walk})
    summary = summarize(quals) if quals else {}
    summary.update(walk_summary(rows))
    summary["motions_per_second"] = len(quals) / max(prof["generate_s"], 1e-9)
    summary["frames_per_second"] = frames_total / max(prof["generate_s"], 1e-9)
    summary["generate_over_forward"] = prof["generate_s"] / max(prof["forward_s"], 1e-9)
    targets = {"skating_p95 < 0.01": summary.get("skating_p95_worst", 1) < 0.01,
               "penetration_p99 < 0.02": summary.get("penetration_p99_worst", 1) < 0.02,
               "max_joint_step < 0.15": summary.get("max_joint_step", 1) < 0.15,
               "agreement >= 0.95": summary.get("agreement_worst", 0) >= 0.95,
               **{name: summary.get(f"{key}_worst", bound) <= bound for name, (key, bound) in WALK_TARGETS.items()}}
    print(f"{'scene':12s} {'program':8s} {'frames':>6s} {'skate95':>8s} {'pen99':>7s} {'penmax':>7s} "
          f"{'jump':>6s} {'agree':>6s} {'gen s':>6s} {'fwd s':>6s}")
    for r in rows:
        if "error" in r:
            print(f"{r['scene']:12s} {r['program']:8s} error: {r['error']}")
            continue
        print(f"{r['scene']:12s} {r['program']:8s} {r['frames']:6d} {100 * r['skating_p95']:7.2f}c "
              f"{100 * r['penetration_p99']:6.2f}c {100 * r['penetration_max']:6.2f}c "
              f"{r['max_joint_step']:6.3f} {r['agreement']:6.3f} {r['generate_s']:6.2f} {r['forward_s']:6.2f}")
    print(f"\nplanned walks: {'scene':12s} {'program':8s} {'face max':>8s} {'face95':>7s} {'turn max':>8s} "
          f"{'kinks':>5s} {'acc max':>7s} {'jerk99':>7s}")
    for r in rows:
        if "walk_facing_error_max_deg" in r:
            print(f"{'':15s}{r['scene']:12s} {r['program']:8s} {r['walk_facing_error_max_deg']:7.1f}d "
                  f"{r['walk_facing_error_p95_deg']:6.1f}d {r['walk_heading_change_max_deg']:7.1f}d "
                  f"{r['walk_heading_kinks']:5d} {r['walk_accel_max']:7.2f} {r['walk_head_jerk_p99']:7.0f}")
    print("(facing error: body vs direction of travel above 0.3 m/s; turn: pelvis direction change per frame; "
          "acc: horizontal pelvis m/s^2; jerk: head m/s^3, p99)")
    print("summary:", {k: (round(v, 4) if isinstance(v, float) else v) for k, v in summary.items()})
    print("targets:", targets)
    print("profile (s):", {k: round(v, 2) for k, v in prof.items()},
          "(generate includes the penetration check's body-model passes)")
    out = {"rows": rows, "summary": summary, "targets": targets, "profile_s": prof,
           "note": "shared 2-core machine, timings noisy; baseline = body-model forward over the same frames"}
    print(json.dumps(out, default=float))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
