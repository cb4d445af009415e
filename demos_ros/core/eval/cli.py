"""Command line of the evaluation.

    python -m demos_ros.core.eval baseline --dataset DIR [--split test] [--max-samples N] [--json PATH]

``baseline`` evaluates, on a generated dataset's split (default ``test``:
scenes never seen in training), given the recorded start body of every
sample, three rows that need no network:

* **P-GT** — the ground truth against itself: zero errors, and the ground
  truth's own Contact, Non-collision, foot skating and joint step (what a
  perfect prediction scores on the physical columns);
* **Constant velocity** — the pelvis and root keep their velocities of the
  last observed frame, the pose is held (:mod:`demos_ros.core.eval.baseline`);
* **Static** — the body stays as it is.

Bodies come from the body model of ``config/body_model.yaml``; the scene SDF
of each test scene is built from its stored ``scene.json`` with
``config/world.yaml``'s grid.  Pose L1 and the FD features use θp when the
dataset stores latents, the axis-angle body pose otherwise (marked ``*`` in
the table).  Prints a markdown table (the paper's column order) and, with
``--json``, writes every value.  Evaluating trained networks comes with them.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import torch
from tqdm import tqdm

from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import BODY_POSE_DIM
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.eval import baseline
from demos_ros.core.eval.config import EvalConfig
from demos_ros.core.eval.driver import (EvalAccumulator, MotionArrays, StartBodies, evaluate_batch, format_table,
                                        motion_bodies)
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.sdf import build_sdf

log = logging.getLogger("demos_ros.eval")

BASELINE_ROWS = ("P-GT", "Constant velocity", "Static")


def _stack(samples: list[dict], key: str) -> np.ndarray:
    return np.stack([s[key] for s in samples])


def _previous_frame(reader: DatasetReader, shard: int, row: int, s: dict) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis and root orientation at frame T-1 of a sample (frame T itself at a motion's first frame)."""
    sh = reader.shards[shard]
    if int(sh["sample_start"][row]) == 0:
        return s["t0"], s["r0"]
    f = int(sh["sample_frame"][row])
    return np.array(sh["frame_t"][f - 1]), np.array(sh["frame_r6"][f - 1])


def _arrays(t, r6, pose, bodies, latent: bool) -> MotionArrays:
    B, K = t.shape[:2]
    return MotionArrays(t=t, r6=r6, pose=pose if latent else pose.reshape(B, K, BODY_POSE_DIM),
                        joints=bodies["joints"], vertices=bodies["vertices"],
                        pose_space="latent" if latent else "axis-angle")


def run_baseline(reader: DatasetReader, rows: np.ndarray, model: BodyModel, cfg: EvalConfig, world: WorldConfig,
                 progress: bool = True) -> dict:
    """EvalResults of the rows of :data:`BASELINE_ROWS` over samples ``rows (S, 2)`` (shard, row)."""
    K = reader.horizon
    latent = reader.has_latent
    per_batch = max(1, cfg.body_chunk // (K + 1))
    scene_of = np.array([reader.motion_scene(int(sh), int(reader.shards[int(sh)]["sample_motion"][int(r)]))
                         for sh, r in rows])
    acc = {name: EvalAccumulator(cfg) for name in BASELINE_ROWS}
    batches = [(int(sc), rows[scene_of == sc][a:a + per_batch]) for sc in np.unique(scene_of)
               for a in range(0, int((scene_of == sc).sum()), per_batch)]
    sdf_scene, sdf = None, None
    for sc, chunk in tqdm(batches, desc="eval baseline", unit="batch", disable=not progress):
        if sc != sdf_scene:
            sdf, sdf_scene = build_sdf(reader.scene_description(sc), world.sdf), sc
        samples = [reader.sample_at(int(sh), int(r)) for sh, r in chunk]
        prev = [_previous_frame(reader, int(sh), int(r), s) for (sh, r), s in zip(chunk, samples)]
        t0, r0, betas = _stack(samples, "t0"), _stack(samples, "r0"), _stack(samples, "betas")
        pose0, hand0 = _stack(samples, "pose0"), _stack(samples, "hand0")
        # ground truth: frame T and the K future frames in one pass
        gt_t = np.concatenate([t0[:, None], _stack(samples, "route_t")], 1)                   # (B, 1 + K, 3)
        gt_r = np.concatenate([r0[:, None], _stack(samples, "route_r")], 1)                   # (B, 1 + K, 6)
        gt_pose = np.concatenate([pose0[:, None], _stack(samples, "pose")], 1)                # (B, 1 + K, 21, 3)
        gt_hand = np.concatenate([hand0[:, None], _stack(samples, "hand")], 1)                # (B, 1 + K, 2, 12)
        body = motion_bodies(model, gt_t, gt_r, betas, gt_pose, gt_hand, cfg.body_chunk)
        gt_b = {k: v[:, 1:] for k, v in body.items()}
        start = StartBodies(t0=t0, r0=r0, joints0=body["joints"][:, 0])
        gt_p = _stack(samples, "latent") if latent else gt_pose[:, 1:]
        gt = _arrays(gt_t[:, 1:], gt_r[:, 1:], gt_p, gt_b, latent)
        pose_held = baseline.held_pose(_stack(samples, "latent0") if latent else pose0, K)
        aa_held, hand_held = baseline.held_pose(pose0, K), baseline.held_pose(hand0, K)
        routes = {
            "Constant velocity": baseline.constant_velocity_route(np.stack([p[0] for p in prev]), t0,
                                                                  np.stack([p[1] for p in prev]), r0, K),
            "Static": baseline.static_route(t0, r0, K),
        }
        acc["P-GT"].add(evaluate_batch(gt, gt, start, cfg, sdf.distance, reader.fps))
        for name, (t, r6) in routes.items():
            b = motion_bodies(model, t, r6, betas, aa_held, hand_held, cfg.body_chunk)
            acc[name].add(evaluate_batch(gt, _arrays(t, r6, pose_held, b, latent), start, cfg, sdf.distance,
                                         reader.fps))
    return {name: a.result() for name, a in acc.items()}


def pick_rows(rows: np.ndarray, max_samples: int) -> np.ndarray:
    """``max_samples`` rows spread evenly over ``rows`` (all of them when 0 or more than there are)."""
    if max_samples <= 0 or max_samples >= len(rows):
        return rows
    return rows[np.linspace(0, len(rows) - 1, max_samples).round().astype(np.int64)]


def _baseline(a: argparse.Namespace) -> int:
    torch.set_num_threads(a.threads)
    cfg = EvalConfig.from_config(a.config)
    try:
        reader = DatasetReader(a.dataset)
        rows = pick_rows(reader.split_index(a.split), a.max_samples)
    except DatasetFormatError as exc:
        log.error("%s", exc)
        return 2
    if len(rows) == 0:
        log.error("%s has no %s samples", a.dataset, a.split)
        return 2
    model = BodyModel.from_config(a.config)
    t = time.perf_counter()
    results = run_baseline(reader, rows, model, cfg, WorldConfig.from_config(a.config), progress=not a.quiet)
    wall = time.perf_counter() - t
    r = next(iter(results.values()))
    print(f"{a.split} split of {a.dataset}: {r.samples} samples, {r.bodies} bodies per row, {wall:.1f} s")
    print(format_table(list(results.items())))
    if a.json:
        Path(a.json).write_text(json.dumps({"dataset": str(a.dataset), "split": a.split, "wall_s": wall,
                                            "config": cfg.__dict__,
                                            "rows": {k: v.as_dict() for k, v in results.items()}}, indent=2))
        print(f"wrote {a.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m demos_ros.core.eval", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("baseline", help="ground truth, constant-velocity and static rows on a dataset split")
    b.add_argument("--dataset", required=True, type=Path, help="dataset directory (python -m demos_ros.core.dataset generate)")
    b.add_argument("--split", default="test", choices=("train", "test"))
    b.add_argument("--max-samples", type=int, default=0, help="evaluate this many samples spread over the split (0: all)")
    b.add_argument("--config", nargs="*", default=None, help="YAML files (default: the shipped config/*.yaml)")
    b.add_argument("--json", type=Path, default=None, help="write every value here")
    b.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=_baseline)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
    return a.func(a)
