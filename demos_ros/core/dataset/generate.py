"""Generate a dataset: N procedural scenes x M motions, cut into unified samples.

One *scene job* runs in a worker process: build the scene from its seed, scan
it and voxel down-sample the scan (stored once per scene), generate M motions
in it, and (optionally) compute SAP/BEP maps at every sample start.  The main
process writes the results in job order, so a seed always gives the same
dataset whatever the number of workers.  Workers use one torch thread each.

Scene seeds are drawn from ``np.random.SeedSequence(seed)``; scene kinds cycle
through ``DatasetConfig.scene_kinds``; the split assigns whole scenes to
train or test (:func:`demos_ros.core.dataset.windows.split_scenes`).
"""
from __future__ import annotations

import dataclasses
import json
import logging
import multiprocessing as mp
import os
import platform
import subprocess
import sys
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Protocol

import numpy as np

from demos_ros.core.dataset import format as fmt
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.record import MotionRecord
from demos_ros.core.dataset.windows import split_scenes, window_starts
from demos_ros.core.dataset.writer import DatasetWriter
from demos_ros.core.perception.cloud import voxel_downsample

log = logging.getLogger(__name__)

MOTION_SOURCES = ("generator", "synthetic")


class GenerationSetupError(RuntimeError):
    """The requested generation cannot run (missing motion generator, bad counts)."""


class MotionSource(Protocol):
    """Makes the motions of one scene."""

    name: str

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        ...


@dataclass(frozen=True)
class SceneJob:
    """Everything a worker needs to build one scene's data."""

    index: int
    seed: int
    kind: str
    split: str
    motions: int
    source: str
    precompute_perception: bool


@dataclass
class SceneResult:
    """What a worker sends back for one scene."""

    job: SceneJob
    scene_id: str
    scene_json: str
    cloud: np.ndarray                         # (N, 3) float32 down-sampled scan
    records: list[MotionRecord]
    perception: list[Optional[dict]]          # per record, SAP/BEP maps at its window starts
    timings: dict[str, float] = field(default_factory=dict)
    scan_points: int = 0


# ------------------------------------------------------------------ workers
_WORKER: dict = {}


def _init_worker(ds_cfg: DatasetConfig, world_cfg, perception_cfg, source: str) -> None:
    """Per-process setup: one torch thread, configs, the motion source (built once)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    # the body layer hands read-only pose arrays to torch (harmless: they are only read)
    warnings.filterwarnings("ignore", message="The given NumPy array is not writable")
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    _WORKER.clear()
    _WORKER.update(ds_cfg=ds_cfg, world_cfg=world_cfg, perception_cfg=perception_cfg,
                   source=make_motion_source(source, world_cfg, ds_cfg), prior=load_prior(ds_cfg))


def _init_pool_worker(*args) -> None:
    """Pool initializer: a failure is kept and raised by the first job (a raising
    initializer would make the pool restart the worker forever)."""
    try:
        _init_worker(*args)
    except Exception as exc:  # noqa: BLE001 - re-raised in run_scene_job
        _WORKER.clear()
        _WORKER["error"] = f"{type(exc).__name__}: {exc}"


def load_prior(ds_cfg: DatasetConfig):
    """The VPoser of ``ds_cfg.prior_checkpoint`` (eval mode), or None without one."""
    if not ds_cfg.prior_checkpoint:
        return None
    from demos_ros.core.body.prior import VPoser

    return VPoser.from_checkpoint(ds_cfg.prior_checkpoint).eval()


def encode_latents(prior, body_pose: np.ndarray, chunk: int = 1024) -> np.ndarray:
    """(T, 21, 3) axis-angle -> (T, 32) float32 theta_p, the prior encoder's mean."""
    import torch

    out = []
    with torch.no_grad():
        for a in range(0, len(body_pose), chunk):
            x = torch.as_tensor(np.asarray(body_pose[a:a + chunk], np.float32))
            out.append(prior.encode(x).mean.numpy().astype(np.float32))   # (n, 32)
    return np.concatenate(out) if out else np.zeros((0, 32), np.float32)


def make_motion_source(name: str, world_cfg, ds_cfg: DatasetConfig) -> MotionSource:
    """``"generator"``: the project's motion generator (demos_ros.core.procedural);
    ``"synthetic"``: kinematic test walks (:mod:`demos_ros.core.dataset.synthetic`)."""
    if name == "synthetic":
        from demos_ros.core.dataset.synthetic import SyntheticMotionSource

        return SyntheticMotionSource(world_cfg, ds_cfg.fps, ds_cfg.motion_seconds)
    if name == "generator":
        from demos_ros.core.dataset.motion_source import GeneratorMotionSource

        return GeneratorMotionSource.create(world_cfg, ds_cfg)
    raise GenerationSetupError(f"motion source {name!r} is not one of {MOTION_SOURCES}")


def check_motion_source(name: str) -> None:
    """Raise :class:`GenerationSetupError` when motion source ``name`` cannot be used here."""
    if name == "synthetic":
        return
    if name != "generator":
        raise GenerationSetupError(f"motion source {name!r} is not one of {MOTION_SOURCES}")
    try:
        import demos_ros.core.procedural.generator  # noqa: F401
    except ImportError as exc:
        raise GenerationSetupError(
            "the motion generator (demos_ros.core.procedural.generator) is not available "
            f"({exc}); use --motions synthetic to exercise the dataset pipeline with kinematic test walks") from exc


def headings(r6: np.ndarray) -> np.ndarray:
    """(S, 6) root orientations -> (S,) yaw of the body's forward (x) axis, rad."""
    from demos_ros.core import rotations

    return np.asarray(rotations.yaw_of_matrix(rotations.rot6d_to_matrix(r6.astype(np.float64))))


def run_scene_job(job: SceneJob) -> SceneResult:
    """Build one scene's cloud, motions and (optionally) perception maps."""
    from demos_ros.core.world.layout import generate_scene
    from demos_ros.core.world.scan import sample_scan

    if "error" in _WORKER:
        raise GenerationSetupError(f"worker setup failed: {_WORKER['error']}")
    ds_cfg: DatasetConfig = _WORKER["ds_cfg"]
    world_cfg = _WORKER["world_cfg"]
    source: MotionSource = _WORKER["source"]
    tm: dict[str, float] = {}
    t0 = time.perf_counter()
    scene = generate_scene(job.seed, job.kind, world_cfg)
    tm["scene"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    scan = sample_scan(scene, world_cfg.scan, seed=job.seed).points
    cloud = voxel_downsample(scan, ds_cfg.cloud_voxel)
    tm["scan"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rng = np.random.default_rng(np.random.SeedSequence([job.seed, job.index, 7]))
    records = source.motions(scene, job.motions, rng)
    tm["motion"] = time.perf_counter() - t0
    if _WORKER.get("prior") is not None:
        t0 = time.perf_counter()
        records = [dataclasses.replace(r, body_latent=encode_latents(_WORKER["prior"], r.body_pose))
                   for r in records]
        tm["latent"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    perception: list[Optional[dict]] = [None] * len(records)
    if job.precompute_perception:
        from demos_ros.core.perception import SceneCloud, perceive_batch

        pcfg = _WORKER["perception_cfg"]
        sc = SceneCloud.from_points(cloud, pcfg)
        for k, rec in enumerate(records):
            starts = window_starts(rec.state, ds_cfg.horizon, ds_cfg.stride)
            if len(starts) == 0:
                perception[k] = {"sap": np.zeros((0, pcfg.L1, pcfg.L2), np.float32),
                                 "sap_mask": np.zeros((0, pcfg.L1, pcfg.L2), bool),
                                 "bep": np.zeros((0, pcfg.M, pcfg.M), np.float32),
                                 "bep_mask": np.zeros((0, pcfg.M, pcfg.M), bool)}
                continue
            p = perceive_batch(sc, rec.t[starts], headings(rec.r6[starts]), pcfg)
            perception[k] = {"sap": p.sap, "sap_mask": p.sap_mask, "bep": p.bep, "bep_mask": p.bep_mask}
    tm["perception"] = time.perf_counter() - t0
    return SceneResult(job, scene.scene_id, scene.to_json(), cloud, records, perception, tm, len(scan))


# --------------------------------------------------------------------- main
def plan_jobs(num_scenes: int, motions_per_scene: int, seed: int, cfg: DatasetConfig, source: str) -> list[SceneJob]:
    """Scene seeds, kinds and splits of a dataset (deterministic for ``seed``)."""
    if num_scenes < 1 or motions_per_scene < 1:
        raise GenerationSetupError(f"need >= 1 scene and >= 1 motion per scene, got {num_scenes} x "
                                   f"{motions_per_scene}")
    seeds = np.random.SeedSequence(seed).generate_state(num_scenes, dtype=np.uint32)
    splits = split_scenes(num_scenes, cfg.test_fraction, seed * 1_000_003 + cfg.split_seed)
    kinds = cfg.scene_kinds
    return [SceneJob(i, int(seeds[i]), kinds[i % len(kinds)], str(splits[i]), motions_per_scene, source,
                     cfg.precompute_perception) for i in range(num_scenes)]


def _versions() -> dict:
    import numpy
    out = {"python": platform.python_version(), "numpy": numpy.__version__,
           "format": fmt.FORMAT_VERSION}
    for mod in ("torch", "scipy", "open3d", "smplx"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - optional: report what is importable
            out[mod] = None
    try:
        import demos_ros

        out["demos_ros"] = getattr(demos_ros, "__version__", None)
    except ImportError:  # pragma: no cover
        out["demos_ros"] = None
    try:
        repo = Path(__file__).resolve().parents[3]
        out["git_commit"] = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                                           text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = None
    return out


def _asdict(cfg) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def generate_dataset(out_dir: str | Path, num_scenes: int, motions_per_scene: int, seed: int = 0,
                     workers: int = 2, source: str = "generator", cfg: Optional[DatasetConfig] = None,
                     world_cfg=None, perception_cfg=None, overwrite: bool = False, progress: bool = True,
                     on_scene: Optional[Callable[[SceneResult], None]] = None) -> dict:
    """Generate the dataset into ``out_dir``; returns the manifest (also written to manifest.json)."""
    from demos_ros.core.perception import PerceptionConfig
    from demos_ros.core.world.config import WorldConfig

    t_start = time.perf_counter()
    cfg = cfg if cfg is not None else DatasetConfig.from_config()
    world_cfg = world_cfg if world_cfg is not None else WorldConfig.from_config()
    perception_cfg = perception_cfg if perception_cfg is not None else PerceptionConfig.from_config()
    if workers < 1:
        raise GenerationSetupError(f"workers must be >= 1, got {workers}")
    jobs = plan_jobs(num_scenes, motions_per_scene, seed, cfg, source)
    versions = _versions()              # of the code that starts the run
    pshape = (perception_cfg.L1, perception_cfg.L2, perception_cfg.M) if cfg.precompute_perception else None
    init_args = (cfg, world_cfg, perception_cfg, source)
    if workers == 1:
        _init_worker(*init_args)        # this process does the work
    else:
        check_motion_source(source)     # fail here, not in every worker; workers build their own
        load_prior(cfg)                 # a bad checkpoint fails here too
    has_latent = bool(cfg.prior_checkpoint)
    writer = DatasetWriter(out_dir, cfg, has_latent=has_latent, perception_shape=pshape, overwrite=overwrite)
    timings = Counter()
    scan_points = []
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        tqdm = None
    bar = tqdm(total=len(jobs), desc="scenes", unit="scene", disable=not progress) if tqdm else None
    n_written = 0

    def consume(res: SceneResult) -> None:
        nonlocal n_written
        t0 = time.perf_counter()
        si = writer.add_scene(res.scene_id, res.job.kind, res.job.seed, res.job.split, res.cloud, res.scene_json)
        for rec, per in zip(res.records, res.perception):
            n_written += writer.add_motion(si, rec, per)
        for k, v in res.timings.items():
            timings[k] += v
        timings["write"] += time.perf_counter() - t0
        scan_points.append(res.scan_points)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(samples=n_written, rate=f"{n_written / (time.perf_counter() - t_start):.0f}/s")
        if on_scene is not None:
            on_scene(res)

    t_pool = time.perf_counter()
    if workers == 1:
        for job in jobs:
            consume(run_scene_job(job))
    else:
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers, initializer=_init_pool_worker, initargs=init_args) as pool:
            for res in pool.imap(run_scene_job, jobs, chunksize=1):
                consume(res)
    t_pool = time.perf_counter() - t_pool
    if bar is not None:
        bar.close()
    t0 = time.perf_counter()
    writer.close()
    timings["write"] += time.perf_counter() - t0
    wall = time.perf_counter() - t_start
    counts = writer.counts()
    total = sum(c["samples"] for c in counts.values())
    manifest = {
        "format": fmt.FORMAT_NAME, "version": fmt.FORMAT_VERSION,
        "seed": seed, "scenes": num_scenes, "motions_per_scene": motions_per_scene,
        "workers": workers, "motion_source": source, "has_latent": has_latent,
        "counts": counts,
        "samples_total": total,
        "config": {"dataset": _asdict(cfg), "world": _asdict(world_cfg), "perception": _asdict(perception_cfg)},
        "versions": versions,
        "timings": {
            "wall_s": wall, "pool_s": t_pool,
            # summed over workers (CPU seconds of each stage), so they may exceed the wall time
            "stage_s": {k: float(v) for k, v in sorted(timings.items())},
            "samples_per_s": total / wall if wall > 0 else None,
            "train_samples_per_s": counts["train"]["samples"] / wall if wall > 0 else None,
        },
        "scan_points_mean": float(np.mean(scan_points)) if scan_points else 0.0,
        "cloud_points_mean": float(np.mean([s["points"] for s in writer.scenes])) if writer.scenes else 0.0,
        "argv": sys.argv,
    }
    (Path(out_dir) / fmt.MANIFEST_FILE).write_text(json.dumps(manifest, indent=1))
    return manifest


def summary_lines(manifest: dict) -> list[str]:
    """Readable lines of what a manifest says was generated."""
    lines = [f"dataset: {manifest['scenes']} scenes x {manifest['motions_per_scene']} motions, seed "
             f"{manifest['seed']}, motion source {manifest['motion_source']}, {manifest['workers']} workers"]
    lines.append(f"{'split':6} {'scenes':>6} {'motions':>7} {'frames':>8} {'samples':>8}   "
                 f"{'idle':>6} {'locom.':>6} {'sitting':>7} {'lying':>6}")
    for split, c in manifest["counts"].items():
        st = c["samples_per_state"]
        lines.append(f"{split:6} {c['scenes']:6d} {c['motions']:7d} {c['frames']:8d} {c['samples']:8d}   "
                     f"{st['idle']:6d} {st['locomotion']:6d} {st['sitting']:7d} {st['lying']:6d}")
    tm = manifest["timings"]
    stages = ", ".join(f"{k} {v:.1f}" for k, v in tm["stage_s"].items())
    lines.append(f"time: {tm['wall_s']:.1f} s wall; {manifest['samples_total']} samples -> "
                 f"{tm['samples_per_s']:.1f} samples/s ({tm['train_samples_per_s']:.1f} train samples/s); "
                 f"stage CPU s: {stages}")
    return lines
