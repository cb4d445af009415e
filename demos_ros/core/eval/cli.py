"""Command line of the evaluation.

    python -m demos_ros.core.eval baseline --dataset DIR [--split test] [--max-samples N] [--json PATH]
    python -m demos_ros.core.eval nets --dataset DIR --checkpoints [NAME=]DIR ... [--prior CKPT]
        [--split test] [--max-samples N] [--samples S] [--seed N] [--no-scene-zeroed] [--json PATH]
    python -m demos_ros.core.eval show --dataset DIR --sample N --out DIR [--checkpoints DIR] [--split test]

``baseline`` evaluates, on a generated dataset's split (default ``test``:
scenes never seen in training), given the recorded start body of every
sample, three rows that need no network:

* **P-GT** — the ground truth against itself: zero errors, and the ground
  truth's own Contact, Non-collision, foot skating and joint step (what a
  perfect prediction scores on the physical columns);
* **Constant velocity** — the pelvis and root keep their velocities of the
  last observed frame, the pose is held (:mod:`demos_ros.core.eval.baseline`);
* **Static** — the body stays as it is.

``nets`` evaluates trained networks (:mod:`demos_ros.core.eval.nets`) in the
same table as P-GT and constant velocity: per checkpoint directory a row
``NAME`` — given the recorded goal (as in the paper's tables) RouteNet
predicts the route and PoseNet the poses with z^p = 0 (the mean of its prior;
deterministic), mapped back to the world with ``nets.inputs.to_world``, θ̂p
decoded by the pose prior and the body model — and a row ``NAME (scene
zeroed)``: the same networks with SAP/BEP maps and scene points replaced by
their empty values.  With ``--samples S`` (default ``eval.diversity_samples``)
the ``NAME`` row also carries the sampling diversity of GoalNet (S goals per
condition, m) and PoseNet (S pose samples along the route, joints in mm and
θp), drawn with ``--seed``.  Several ``NAME=DIR`` give the ablation rows.

Bodies come from the body model of ``config/body_model.yaml``; the scene SDF
of each test scene is built from its stored ``scene.json`` with
``config/world.yaml``'s grid.  Pose L1 and the FD features use θp when the
dataset stores latents, the axis-angle body pose otherwise (marked ``*`` in
the table; for the networks, the prior's decoding of θ̂p).  Prints a
markdown table (the paper's column order) and, with ``--json``, writes every
value.

``show`` draws one sample's predicted and recorded motion (:mod:`demos_ros.core.eval.show`).
A bad dataset, checkpoint or prior is one error line naming the file
and exit status 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
import torch
from tqdm import tqdm

from torch.utils.data import default_collate

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.prior import VPoser
from demos_ros.core.constants import BODY_LATENT_DIM, BODY_POSE_DIM, NUM_BODY_JOINTS
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset
from demos_ros.core.eval import baseline
from demos_ros.core.eval import nets as evalnets
from demos_ros.core.eval import show
from demos_ros.core.eval.config import EvalConfig
from demos_ros.core.eval.driver import (EvalAccumulator, EvalResult, MotionArrays, StartBodies, evaluate_batch,
                                        evaluate_diversity, format_table, motion_bodies)
from demos_ros.core.nets.bundle import GOAL_FILE, POSE_FILE, PRIOR_FILE, ROUTE_FILE, Networks, load_networks, load_prior
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.perception import PerceptionConfig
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


@dataclass
class EvalBatch:
    """One batch of test samples (all from one scene) and what every row is compared with."""

    indices: np.ndarray          # (B,) positions in the split index
    rows: np.ndarray             # (B, 2) (shard, row) of each sample
    samples: list[dict]          # DatasetReader.sample_at of each
    gt: MotionArrays             # the recorded K future frames with their bodies
    start: StartBodies           # the recorded body at frame T
    scene_distance: object       # the scene's SDF distance callable (N, 3) -> (N,)


#: A row of the table: predictions with bodies for one batch (same pose space as ``batch.gt``).
Predictor = Callable[[EvalBatch], MotionArrays]


def ground_truth(samples: list[dict], model: BodyModel, cfg: EvalConfig,
                 latent: bool) -> tuple[MotionArrays, StartBodies]:
    """The recorded future of ``samples`` (frame T and the K future frames in one body-model pass)."""
    t0, r0, betas = _stack(samples, "t0"), _stack(samples, "r0"), _stack(samples, "betas")
    gt_t = np.concatenate([t0[:, None], _stack(samples, "route_t")], 1)                       # (B, 1 + K, 3)
    gt_r = np.concatenate([r0[:, None], _stack(samples, "route_r")], 1)                       # (B, 1 + K, 6)
    gt_pose = np.concatenate([_stack(samples, "pose0")[:, None], _stack(samples, "pose")], 1)  # (B, 1 + K, 21, 3)
    gt_hand = np.concatenate([_stack(samples, "hand0")[:, None], _stack(samples, "hand")], 1)  # (B, 1 + K, 2, 12)
    body = motion_bodies(model, gt_t, gt_r, betas, gt_pose, gt_hand, cfg.body_chunk)
    gt_b = {k: v[:, 1:] for k, v in body.items()}
    start = StartBodies(t0=t0, r0=r0, joints0=body["joints"][:, 0])
    gt_p = _stack(samples, "latent") if latent else gt_pose[:, 1:]
    return _arrays(gt_t[:, 1:], gt_r[:, 1:], gt_p, gt_b, latent), start


def evaluate_rows(reader: DatasetReader, split: str, indices: np.ndarray, predictors: dict[str, Predictor],
                  model: BodyModel, cfg: EvalConfig, world: WorldConfig, progress: bool = True,
                  desc: str = "eval") -> dict[str, EvalResult]:
    """EvalResults of named predictors over the samples ``indices`` of ``split``, batched by scene
    (one scene SDF per batch), every row against the same ground truth."""
    rows = reader.split_index(split)[indices]
    latent = reader.has_latent
    per_batch = max(1, cfg.body_chunk // (reader.horizon + 1))
    scene_of = np.array([reader.motion_scene(int(sh), int(reader.shards[int(sh)]["sample_motion"][int(r)]))
                         for sh, r in rows])
    acc = {name: EvalAccumulator(cfg) for name in predictors}
    batches = [(int(sc), np.flatnonzero(scene_of == sc)[a:a + per_batch]) for sc in np.unique(scene_of)
               for a in range(0, int((scene_of == sc).sum()), per_batch)]
    sdf_scene, sdf = None, None
    for sc, pos in tqdm(batches, desc=desc, unit="batch", disable=not progress):
        if sc != sdf_scene:
            sdf, sdf_scene = build_sdf(reader.scene_description(sc), world.sdf), sc
        samples = [reader.sample_at(int(sh), int(r)) for sh, r in rows[pos]]
        gt, start = ground_truth(samples, model, cfg, latent)
        batch = EvalBatch(indices[pos], rows[pos], samples, gt, start, sdf.distance)
        for name, predict in predictors.items():
            acc[name].add(evaluate_batch(gt, predict(batch), start, cfg, sdf.distance, reader.fps))
    return {name: a.result() for name, a in acc.items()}


def baseline_predictors(reader: DatasetReader, model: BodyModel, cfg: EvalConfig) -> dict[str, Predictor]:
    """The rows of :data:`BASELINE_ROWS`: the ground truth, constant velocity and static (pose held)."""
    K, latent = reader.horizon, reader.has_latent

    def held(b: EvalBatch, route: Callable) -> MotionArrays:
        s = b.samples
        t0, r0, pose0 = _stack(s, "t0"), _stack(s, "r0"), _stack(s, "pose0")
        t, r6 = route(b, t0, r0)
        bodies = motion_bodies(model, t, r6, _stack(s, "betas"), baseline.held_pose(pose0, K),
                               baseline.held_pose(_stack(s, "hand0"), K), cfg.body_chunk)
        return _arrays(t, r6, baseline.held_pose(_stack(s, "latent0") if latent else pose0, K), bodies, latent)

    def constant_velocity(b: EvalBatch, t0, r0):
        prev = [_previous_frame(reader, int(sh), int(r), s) for (sh, r), s in zip(b.rows, b.samples)]
        return baseline.constant_velocity_route(np.stack([p[0] for p in prev]), t0, np.stack([p[1] for p in prev]),
                                                r0, K)

    return {"P-GT": lambda b: b.gt,
            "Constant velocity": lambda b: held(b, constant_velocity),
            "Static": lambda b: held(b, lambda _, t0, r0: baseline.static_route(t0, r0, K))}


def run_baseline(reader: DatasetReader, rows: np.ndarray, model: BodyModel, cfg: EvalConfig, world: WorldConfig,
                 progress: bool = True, split: str = "test") -> dict:
    """EvalResults of the rows of :data:`BASELINE_ROWS` over the samples ``rows`` (positions in ``split``)."""
    return evaluate_rows(reader, split, rows, baseline_predictors(reader, model, cfg), model, cfg, world, progress,
                         "eval baseline")


def _net_motion(m: evalnets.WorldMotion, betas: np.ndarray, prior: VPoser, model: BodyModel, cfg: EvalConfig,
                latent: bool, vertices: bool = True) -> MotionArrays:
    """Bodies of a hypothesised motion: θ̂p decoded by ``prior``, then the body model."""
    B, K = m.t.shape[:2]
    with torch.no_grad():
        aa = prior.decode(torch.from_numpy(m.latent).reshape(B * K, BODY_LATENT_DIM))   # (B K, 21, 3)
    aa = aa.reshape(B, K, NUM_BODY_JOINTS, 3).numpy()                                  # (B, K, 21, 3)
    bodies = motion_bodies(model, m.t, m.r6, betas, aa, m.hand, cfg.body_chunk, vertices=vertices)
    if not vertices:
        bodies["vertices"] = None
    return _arrays(m.t, m.r6, m.latent if latent else aa, bodies, latent)


@dataclass
class NetRows:
    """Rows of trained networks: ``predictors`` for :func:`evaluate_rows`, diversity samples on the side."""

    predictors: dict[str, Predictor]
    goal_samples: dict[str, list[np.ndarray]]       # per set: (B, S, 3) per batch
    joint_samples: dict[str, list[np.ndarray]]      # per set: (B, S, K, 55, 3) per batch
    latent_samples: dict[str, list[np.ndarray]]     # per set: (B, S, K, 32) per batch

    def diversity(self, name: str):
        if not self.goal_samples.get(name):
            return None
        cat = lambda d: np.concatenate(d[name])  # noqa: E731
        return evaluate_diversity(goal_samples=cat(self.goal_samples), joint_samples=cat(self.joint_samples),
                                  latent_samples=cat(self.latent_samples))


def net_rows(reader: DatasetReader, split: str, sets: Sequence[Networks], model: BodyModel,
             cfg: EvalConfig, perception: PerceptionConfig, samples: int, seed: int,
             scene_zeroed: bool = True) -> NetRows:
    """Per checkpoint set a row ``NAME`` (recorded goal, RouteNet route, PoseNet poses at z^p = 0) and
    ``NAME (scene zeroed)`` (the same with :func:`~demos_ros.core.eval.nets.zero_scene` inputs);
    with ``samples`` S >= 2, S GoalNet goals and S PoseNet samples per condition for the diversity.
    Sampling uses one ``torch.Generator`` per set seeded with ``seed`` (batches in a fixed order)."""
    ds = DemosDataset(reader.root, split, crop_points=max(n.num_points for n in sets),
                      perception="stored" if reader.has_perception else "compute", perception_cfg=perception)
    latent = reader.has_latent
    cache: dict = {}

    def torch_batch(b: EvalBatch) -> dict:
        key = tuple(int(i) for i in b.indices)
        if key not in cache:
            cache.clear()
            cache[key] = default_collate([ds[int(i)] for i in b.indices])
        return cache[key]

    rows = NetRows({}, {}, {}, {})
    for nets in sets:
        prior = nets.prior
        gen = torch.Generator().manual_seed(seed)
        for d in (rows.goal_samples, rows.joint_samples, rows.latent_samples):
            d[nets.name] = []

        def row(b: EvalBatch, nets=nets, prior=prior, gen=gen) -> MotionArrays:
            x, frame = network_inputs(torch_batch(b), prior, nets.num_points)
            betas = _stack(b.samples, "betas")
            if samples >= 2:
                rows.goal_samples[nets.name].append(evalnets.sample_goals(nets, x, frame, samples, gen))
                draws = [_net_motion(m, betas, prior, model, cfg, True, vertices=False)
                         for m in evalnets.sample_poses(nets, x, frame, samples, gen)]
                rows.joint_samples[nets.name].append(np.stack([np.asarray(d.joints) for d in draws], 1))
                rows.latent_samples[nets.name].append(np.stack([np.asarray(d.pose) for d in draws], 1))
            return _net_motion(evalnets.predict(nets, x, frame), betas, prior, model, cfg, latent)

        def zeroed(b: EvalBatch, nets=nets, prior=prior) -> MotionArrays:
            x, frame = network_inputs(torch_batch(b), prior, nets.num_points)
            m = evalnets.predict(nets, evalnets.zero_scene(x, perception), frame)
            return _net_motion(m, _stack(b.samples, "betas"), prior, model, cfg, latent)

        rows.predictors[nets.name] = row
        if scene_zeroed:
            rows.predictors[f"{nets.name} (scene zeroed)"] = zeroed
    return rows


def pick_samples(count: int, max_samples: int) -> np.ndarray:
    """Positions of ``max_samples`` samples spread evenly over ``count`` (all of them when 0 or more than there are)."""
    if max_samples <= 0 or max_samples >= count:
        return np.arange(count)
    return np.linspace(0, count - 1, max_samples).round().astype(np.int64)


def _baseline(a: argparse.Namespace) -> int:
    torch.set_num_threads(a.threads)
    cfg = EvalConfig.from_config(a.config)
    try:
        reader = DatasetReader(a.dataset)
        rows = pick_samples(len(reader.split_index(a.split)), a.max_samples)
    except DatasetFormatError as exc:
        log.error("%s", exc)
        return 2
    if len(rows) == 0:
        log.error("%s has no %s samples", a.dataset, a.split)
        return 2
    model = BodyModel.from_config(a.config)
    t = time.perf_counter()
    results = run_baseline(reader, rows, model, cfg, WorldConfig.from_config(a.config), progress=not a.quiet,
                           split=a.split)
    wall = time.perf_counter() - t
    r = next(iter(results.values()))
    print(f"{a.split} split of {a.dataset}: {r.samples} samples, {r.bodies} bodies per row, {wall:.1f} s")
    print(format_table(list(results.items())))
    if a.json:
        _write_json(a.json, a, cfg, results, wall)
    return 0


def parse_checkpoints(specs: Sequence[str]) -> list[tuple[str, Path]]:
    """``NAME=DIR`` or ``DIR`` (named "Ours" when alone, else by the directory's name) -> (name, dir)."""
    out = []
    for spec in specs:
        name, sep, d = spec.partition("=")
        if not sep:
            name, d = ("Ours" if len(specs) == 1 else Path(spec).name), spec
        if not name or not d:
            raise ValueError(f"--checkpoints {spec!r}: expected NAME=DIR or DIR")
        out.append((name, Path(d)))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ValueError(f"--checkpoints: row names repeat ({names}); name them NAME=DIR")
    return out


def _write_json(path: Path, a: argparse.Namespace, cfg: EvalConfig, results: dict, wall: float, **extra) -> None:
    path.write_text(json.dumps({"dataset": str(a.dataset), "split": a.split, "wall_s": wall, "config": cfg.__dict__,
                                **extra, "rows": {k: v.as_dict() for k, v in results.items()}}, indent=2))
    print(f"wrote {path}")


def _nets(a: argparse.Namespace) -> int:
    torch.set_num_threads(a.threads)
    cfg = EvalConfig.from_config(a.config)
    samples = cfg.diversity_samples if a.samples is None else a.samples
    try:
        specs = parse_checkpoints(a.checkpoints)
        reader = DatasetReader(a.dataset)
        indices = pick_samples(len(reader.split_index(a.split)), a.max_samples)
        shared_prior = load_prior(a.prior) if a.prior is not None else None
        sets = [load_networks(d, name=name, prior=shared_prior) for name, d in specs]
    except (DatasetFormatError, CheckpointError, ValueError) as exc:
        log.error("%s", exc)
        return 2
    if len(indices) == 0:
        log.error("%s has no %s samples", a.dataset, a.split)
        return 2
    if samples == 1 or samples < 0:
        log.error("--samples %d: the diversity needs at least 2 samples per condition (0: none)", samples)
        return 2
    model = BodyModel.from_config(a.config)
    torch.manual_seed(a.seed)
    t = time.perf_counter()
    predictors = baseline_predictors(reader, model, cfg)
    predictors.pop("Static")
    rows = net_rows(reader, a.split, sets, model, cfg, PerceptionConfig.from_config(a.config), samples, a.seed,
                    scene_zeroed=not a.no_scene_zeroed)
    predictors.update(rows.predictors)
    results = evaluate_rows(reader, a.split, indices, predictors, model, cfg, WorldConfig.from_config(a.config),
                            progress=not a.quiet, desc="eval nets")
    for nets in sets:
        results[nets.name] = dataclasses.replace(results[nets.name], diversity=rows.diversity(nets.name))
    wall = time.perf_counter() - t
    r = next(iter(results.values()))
    print(f"{a.split} split of {a.dataset}: {r.samples} samples, {r.bodies} bodies per row, {wall:.1f} s; "
          f"recorded goals, RouteNet route, PoseNet poses at z^p = 0"
          + (f"; diversity: {samples} samples per condition, seed {a.seed}" if samples else ""))
    print(format_table(list(results.items())))
    if a.json:
        _write_json(a.json, a, cfg, results, wall, checkpoints={n: str(d) for n, d in specs},
                    prior=None if a.prior is None else str(a.prior), seed=a.seed, diversity_samples=samples,
                    pose_latent="z^p = 0")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", required=True, type=Path, help="dataset directory (python -m demos_ros.core.dataset generate)")
    p.add_argument("--split", default="test", choices=("train", "test"))
    p.add_argument("--max-samples", type=int, default=0, help="evaluate this many samples spread over the split (0: all)")
    p.add_argument("--config", nargs="*", default=None, help="YAML files (default: the shipped config/*.yaml)")
    p.add_argument("--json", type=Path, default=None, help="write every value here")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _show(a: argparse.Namespace) -> int:
    torch.set_num_threads(a.threads)
    try:
        reader = DatasetReader(a.dataset)
        nets = load_networks(a.checkpoints, prior=a.prior)
        info = show.show_sample(reader, a.split, a.sample, nets, BodyModel.from_config(a.config), a.out, a.every)
    except (DatasetFormatError, CheckpointError, IndexError) as exc:
        log.error("%s", exc)
        return 2
    print(f"{info['scene']} {a.split} sample {a.sample} with {nets.directory}: route L1 {info['transl_l1_m'] * 100:.1f} cm, "
          f"final position off by {info['final_position_error_m'] * 100:.1f} cm; wrote {a.out}/side_by_side.png, "
          f"prediction/ and recorded/ frames" + (" and MP4s" if info["videos"]["prediction"] else ""))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m demos_ros.core.eval", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("baseline", help="ground truth, constant-velocity and static rows on a dataset split")
    _common(b)
    b.set_defaults(func=_baseline)
    n = sub.add_parser("nets", help="trained GoalNet/RouteNet/PoseNet rows (and scene zeroed, diversity) "
                                    "beside the ground truth and constant velocity")
    _common(n)
    n.add_argument("--checkpoints", required=True, nargs="+", metavar="NAME=DIR",
                   help=f"checkpoint directories ({GOAL_FILE}, {ROUTE_FILE}, {POSE_FILE}"
                        f" [, {PRIOR_FILE}]), one row each (ablations: Backbone=DIR1 +SAP=DIR2 ...)")
    n.add_argument("--prior", type=Path, default=None,
                   help=f"pose prior decoding θp for every row (default: {PRIOR_FILE} in each directory)")
    n.add_argument("--samples", type=int, default=None,
                   help="GoalNet goals and PoseNet poses drawn per condition for the diversity "
                        "(default: eval.diversity_samples; 0: no diversity)")
    n.add_argument("--seed", type=int, default=0, help="seed of the diversity samples")
    n.add_argument("--no-scene-zeroed", action="store_true", help="leave out the scene-zeroed rows")
    n.set_defaults(func=_nets)
    s = sub.add_parser("show", help="draw the networks' motion for one sample beside the recorded one (PNG, MP4)")
    s.add_argument("--dataset", type=Path, required=True, help="dataset directory (python -m demos_ros.core.dataset)")
    s.add_argument("--sample", type=int, default=0, help="sample index in --split")
    s.add_argument("--split", default="test", choices=("train", "test"))
    s.add_argument("--checkpoints", type=Path, default=None,
                   help="directory of the networks and prior (default: the shipped demos_ros/weights)")
    s.add_argument("--prior", type=Path, default=None, help="pose prior (default: prior.pt beside the networks)")
    s.add_argument("--out", type=Path, required=True, help="output directory")
    s.add_argument("--every", type=int, default=3, help="draw every n-th frame")
    s.add_argument("--config", nargs="*", default=None, help="YAML files (default: the shipped config/*.yaml)")
    s.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    s.set_defaults(func=_show)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
    return a.func(a)
