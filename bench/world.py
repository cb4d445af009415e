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
                                    [--lie-rooms 30-44] [--lie-statures 1.5,1.7,1.9]

Sit-to-stand balance (every sit and lie motion, demos_ros.core.eval.transfer):
trunk lean at seat-off, the pelvis's place in the heel-to-toe support, the
peak lean and when it comes; the stand-to-sit is measured the same way with
its time reversed (its "seat-off" is the touch-down).  ``joins``: the head's
largest step across a segment join against the steps beside it.
``--lie-rooms``: share of the procedural rooms with a bed (those seeds) in
which a lie motion is made for bodies of each stature.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench._report import emit_json  # noqa: E402
from demos_ros.core.body.sequence import forward_record  # noqa: E402
from demos_ros.core.eval.travel import travel_figures  # noqa: E402
from demos_ros.core.eval.transfer import seat_off_frame, sit_to_stand  # noqa: E402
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


HEAD = 15                     # SMPL-X head joint
#: the gluteus's lowest vertex rising this far above its seated height is seat-off
SEAT_OFF_RISE = 0.01


def transfer_figures(rec, joints: np.ndarray, vertices: np.ndarray, parts) -> list[dict]:
    """Sit-to-stand figures of every ``stand_up`` segment of ``rec`` and, time-reversed, of
    every ``sit_down`` (from the seated frame next to it to standing)."""
    glute = np.asarray(parts["gluteus"])
    feet = np.concatenate([np.asarray(parts[k]) for k in ("left_heel", "right_heel", "left_toe", "right_toe")])
    out = []
    for name, a, k in rec.labels.segments:
        if name == "stand_up":
            idx = np.arange(a - 1, a + k)                       # the last seated frame, then the rise
        elif name == "sit_down":
            idx = np.arange(a + k, a - 2, -1)                   # the first seated frame back to standing
        else:
            continue
        idx = idx[(idx >= 0) & (idx < len(joints))]
        try:
            off = seat_off_frame(vertices[idx][:, glute, 2].min(1), SEAT_OFF_RISE)
        except ValueError as exc:
            out.append({"segment": name, "first_frame": int(a), "error": str(exc)})
            continue
        f = sit_to_stand(joints[idx], off, vertices[idx][:, feet])
        out.append({"segment": name, "first_frame": int(a), "frames": int(k), **f.as_dict()})
    return out


def join_jumps(rec, joints: np.ndarray) -> list[dict]:
    """Head step (m/frame) across each segment join (the largest of the steps into the last
    frame before the join, into the first frame after it and the one between) against the
    median step of the 6 frames on either side: a jump is a step much larger than its neighbours."""
    step = np.linalg.norm(np.diff(joints[:, HEAD], axis=0), axis=1)   # (T-1,) step into frame i+1
    segs = rec.labels.segments
    out = []
    for (n0, _, _), (n1, a, _) in zip(segs[:-1], segs[1:]):
        if a < 9 or a + 7 >= len(joints):
            continue
        beside = np.median(np.r_[step[a - 9:a - 3], step[a + 1:a + 7]])
        out.append({"join": f"{n0}->{n1}", "frame": int(a), "head_step": float(step[a - 2:a + 1].max()),
                    "head_step_beside": float(beside)})
    return out


def stature_betas(gen: MotionGenerator, stature: float) -> np.ndarray:
    """Betas of the body of ``stature`` m (first shape coefficient; the others 0)."""
    return gen.betas_for_stature(stature)


def lie_coverage(gen: MotionGenerator, seeds, statures) -> dict:
    """Rooms (procedural, ``seeds``) that have a bed, and in how many of them a lie motion
    is made, per body stature; with each failure's message."""
    bed_rooms, made, failures = [], {str(h): 0 for h in statures}, []
    for s in seeds:
        ctx = SceneContext.build(generate_scene(s, "room"))
        if not ctx.semantics.beds:
            continue
        bed_rooms.append(ctx.scene.scene_id)
        for h in statures:
            try:
                gen.generate(ctx, s, "lie", betas=stature_betas(gen, h))
                made[str(h)] += 1
            except MotionGenerationError as exc:
                failures.append({"scene": ctx.scene.scene_id, "stature": h, "error": str(exc)})
    n = max(len(bed_rooms), 1)
    return {"rooms": len(list(seeds)), "bed_rooms": len(bed_rooms), "lie_made": made,
            "lie_share": {h: m / n for h, m in made.items()},
            "lie_share_worst": min(made.values()) / n if made else 0.0, "failures": failures}


def _seeds(text: str) -> list[int]:
    if not text:
        return []
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--programs", default="walk,sit,lie")
    ap.add_argument("--kinds", default="room", help="scene kinds, cycled over the scenes (room,street,hall)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None)
    ap.add_argument("--speed", type=float, default=None,
                    help="walk every motion at this speed (m/s) instead of sampling speed_range")
    ap.add_argument("--lie-rooms", default="", help="room seeds A-B: measure lie coverage over them (slow)")
    ap.add_argument("--lie-statures", default="1.5,1.7,1.9", help="body statures (m) for --lie-rooms")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    speed = {} if args.speed is None else {"speed_range": (args.speed, args.speed)}
    gen = MotionGenerator.from_config(**speed)
    rows, quals, transfers, joins = [], [], [], []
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
            transfers += [{"scene": ctx.scene.scene_id, "program": program, **f}
                          for f in transfer_figures(rec, fw["joints"], fw["vertices"], gen.parts)]
            joins += [{"scene": ctx.scene.scene_id, "program": program, **j} for j in join_jumps(rec, fw["joints"])]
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
    rises = [f for f in transfers if f["segment"] == "stand_up" and "error" not in f]
    if rises:
        summary["stand_up_lean_at_seat_off_min_deg"] = min(f["lean_at_seat_off_deg"] for f in rises)
        summary["stand_up_pelvis_ahead_of_heel_min"] = min(f["pelvis_ahead_of_heel"] for f in rises)
        summary["stand_up_within_support_share"] = float(np.mean([f["within_support"] for f in rises]))
        targets["stand_up lean at seat-off >= 30 deg"] = summary["stand_up_lean_at_seat_off_min_deg"] >= 30.0
        targets["stand_up pelvis within the foot support"] = summary["stand_up_within_support_share"] == 1.0
    if joins:
        worst = max(joins, key=lambda j: j["head_step"] - j["head_step_beside"])
        summary["join_head_excess_max"] = worst["head_step"] - worst["head_step_beside"]
        summary["join_head_excess_at"] = worst["join"]
    print(f"{'scene':12s} {'program':8s} {'segment':9s} {'seatoff':>7s} {'lean':>6s} {'heel+':>6s} "
          f"{'toe+':>6s} {'in':>3s} {'peak':>6s} {'peak@s':>7s}")
    for f in transfers:
        if "error" in f:
            print(f"{f['scene']:12s} {f['program']:8s} {f['segment']:9s} error: {f['error']}")
            continue
        print(f"{f['scene']:12s} {f['program']:8s} {f['segment']:9s} {f['seat_off']:7d} "
              f"{f['lean_at_seat_off_deg']:6.1f} {f['pelvis_ahead_of_heel']:6.3f} {f['pelvis_behind_toe']:6.3f} "
              f"{'y' if f['within_support'] else 'n':>3s} {f['peak_lean_deg']:6.1f} "
              f"{f['peak_lean_after_seat_off_s']:7.2f}")
    lie = None
    if args.lie_rooms:
        lie = lie_coverage(gen, _seeds(args.lie_rooms), [float(h) for h in args.lie_statures.split(",")])
        print(f"lie coverage: {lie['bed_rooms']} of {lie['rooms']} rooms have a bed; lie made per stature "
              f"{lie['lie_made']}")
        for f in lie["failures"]:
            print(f"  {f['scene']} stature {f['stature']}: {f['error']}")
        targets["lie in >= 90 % of bed rooms"] = lie["lie_share_worst"] >= 0.9
    print("summary:", {k: (round(v, 4) if isinstance(v, float) else v) for k, v in summary.items()})
    print("targets:", targets)
    print("profile (s):", {k: round(v, 2) for k, v in prof.items()},
          "(generate includes the penetration check's body-model passes)")
    out = {"rows": rows, "summary": summary, "targets": targets, "profile_s": prof,
           "sit_to_stand": transfers, "joins": joins, "lie_coverage": lie,
           "note": "shared 2-core machine, timings noisy; baseline = body-model forward over the same frames"}
    emit_json(out, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
