"""Generate a dataset: N procedural scenes x M motions, cut into unified samples.

One *scene job* is run by a :class:`SceneWorker`: build the scene from its
seed, scan it and voxel down-sample the scan (stored once per scene), make M
motions in it with the motion source, and (optionally) compute SAP/BEP maps at
every sample start.  :func:`run_scene_jobs` runs the jobs in this process or
in a :class:`ScenePool` of worker processes (each set up once from one
:class:`GenerationSetup`, one torch thread each) and hands the results back
in job order, so the main process writes them in job order and a seed always
gives the same dataset whatever the number of workers.

Everything arrives typed: the configs, and for the ``generator`` source the
:class:`~demos_ros.core.procedural.generator.MotionGenerator`, are built by
the entry point (``python -m demos_ros.core.dataset generate``, the
benchmarks) and passed in; nothing here reads a config file.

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
import pickle
import platform
import queue
import subprocess
import sys
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Optional, Protocol, Sequence

import numpy as np
import torch

try:
    from tqdm import tqdm
except ImportError:  # pragma: no cover - tqdm is a dependency
    tqdm = None

import demos_ros
from demos_ros.core import rotations
from demos_ros.core.constants import FPS
from demos_ros.core.body.prior import VPoser
from demos_ros.core.dataset import format as fmt
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.format import GenerationSetupError
from demos_ros.core.dataset.balance import StateBalancedSource
from demos_ros.core.dataset.motion_source import GeneratorMotionSource
from demos_ros.core.dataset.synthetic import SyntheticMotionSource
from demos_ros.core.dataset.windows import split_scenes, window_starts
from demos_ros.core.dataset.writer import DatasetWriter
from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive_batch
from demos_ros.core.perception.cloud import voxel_downsample
from demos_ros.core.procedural.generator import MotionGenerator
from demos_ros.core.record import MotionRecord
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.scan import sample_scan

log = logging.getLogger(__name__)

MOTION_SOURCES = ("generator", "synthetic")
#: s between checks that the worker processes are still alive while waiting for a result
_POLL_S = 1.0


class MotionSource(Protocol):
    """Makes the motions of one scene."""

    name: str

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        ...


@dataclass(frozen=True)
class SceneJob:
    """Everything a worker needs to know about one scene."""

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


@dataclass(frozen=True)
class GenerationSetup:
    """What every scene worker holds: built once by the caller, sent once to each worker process."""

    ds_cfg: DatasetConfig
    world_cfg: WorldConfig
    perception_cfg: PerceptionConfig
    source: MotionSource                      # makes the motions of a scene
    prior: Optional[VPoser] = None            # encodes theta_p of every frame when given


# ------------------------------------------------------------------ set-up
def load_prior(ds_cfg: DatasetConfig) -> Optional[VPoser]:
    """The VPoser of ``ds_cfg.prior_checkpoint`` (eval mode), or None without one."""
    if not ds_cfg.prior_checkpoint:
        return None
    return VPoser.from_checkpoint(ds_cfg.prior_checkpoint).eval()


def make_motion_source(name: str, world_cfg: WorldConfig, ds_cfg: DatasetConfig,
                       generator: Optional[MotionGenerator] = None, balance_states: bool = False) -> MotionSource:
    """``"generator"``: ``generator`` (the project's motion generator, built by the entry
    point, e.g. ``MotionGenerator.from_config()``), with ``balance_states`` its programs
    picked to balance the states (:mod:`demos_ros.core.dataset.balance`); ``"synthetic"``:
    kinematic test walks (:mod:`demos_ros.core.dataset.synthetic`)."""
    if name == "synthetic":
        return SyntheticMotionSource(world_cfg, FPS, ds_cfg.motion_seconds)
    if name == "generator":
        if generator is None:
            raise GenerationSetupError(
                "the generator motion source needs a MotionGenerator: build one with "
                "demos_ros.core.procedural.generator.MotionGenerator.from_config() and pass it as generator=, "
                "or use the synthetic source (--motions synthetic)")
        if balance_states:
            return StateBalancedSource(generator, world_cfg, ds_cfg)
        return GeneratorMotionSource(generator, world_cfg, ds_cfg)
    raise GenerationSetupError(f"motion source {name!r} is not one of {MOTION_SOURCES}")


def generation_setup(source: str, ds_cfg: DatasetConfig, world_cfg: WorldConfig,
                     perception_cfg: PerceptionConfig,
                     generator: Optional[MotionGenerator] = None, balance_states: bool = False) -> GenerationSetup:
    """The set-up of every worker: motion source ``source`` (see :func:`make_motion_source`)
    and the pose prior of ``ds_cfg.prior_checkpoint`` (a bad checkpoint fails here)."""
    return GenerationSetup(ds_cfg, world_cfg, perception_cfg,
                           make_motion_source(source, world_cfg, ds_cfg, generator, balance_states),
                           load_prior(ds_cfg))


def configure_process() -> None:
    """One torch thread, and no warning for the read-only pose arrays the body layer
    hands to torch (harmless: they are only read)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    warnings.filterwarnings("ignore", message="The given NumPy array is not writable")
    torch.set_num_threads(1)


# ------------------------------------------------------------------ one scene
def encode_latents(prior: VPoser, body_pose: np.ndarray, chunk: int = 1024) -> np.ndarray:
    """(T, 21, 3) axis-angle -> (T, 32) float32 theta_p, the prior encoder's mean."""
    out = []
    with torch.no_grad():
        for a in range(0, len(body_pose), chunk):
            x = torch.as_tensor(np.asarray(body_pose[a:a + chunk], np.float32))
            out.append(prior.encode(x).mean.numpy().astype(np.float32))   # (n, 32)
    return np.concatenate(out) if out else np.zeros((0, 32), np.float32)


def headings(r6: np.ndarray) -> np.ndarray:
    """(S, 6) root orientations -> (S,) body heading, rad (:func:`rotations.body_heading`:
    defined and continuous in every posture, lying included)."""
    return np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(r6.astype(np.float64))))


def scene_perception(cloud: np.ndarray, records: Sequence[MotionRecord], ds_cfg: DatasetConfig,
                     pcfg: PerceptionConfig) -> list[dict]:
    """SAP/BEP maps of every record at its window starts (S of them): ``sap``,
    ``sap_mask`` (S, L1, L2) and ``bep``, ``bep_mask`` (S, M, M), in the frame of the
    body heading at each start."""
    sc = SceneCloud.from_points(cloud, pcfg)
    out = []
    for rec in records:
        starts = window_starts(rec.state, ds_cfg.horizon, ds_cfg.stride)
        if len(starts) == 0:
            out.append({"sap": np.zeros((0, pcfg.L1, pcfg.L2), np.float32),
                        "sap_mask": np.zeros((0, pcfg.L1, pcfg.L2), bool),
                        "bep": np.zeros((0, pcfg.M, pcfg.M), np.float32),
                        "bep_mask": np.zeros((0, pcfg.M, pcfg.M), bool)})
            continue
        p = perceive_batch(sc, rec.t[starts], headings(rec.r6[starts]), pcfg)
        out.append({"sap": p.sap, "sap_mask": p.sap_mask, "bep": p.bep, "bep_mask": p.bep_mask})
    return out


class SceneWorker:
    """Runs scene jobs in the process that holds it (set up once per process)."""

    def __init__(self, setup: GenerationSetup) -> None:
        configure_process()
        self.setup = setup

    def run(self, job: SceneJob) -> SceneResult:
        """Build one scene's cloud, motions and (optionally) perception maps."""
        s = self.setup
        tm: dict[str, float] = {}
        t0 = time.perf_counter()
        scene = generate_scene(job.seed, job.kind, s.world_cfg)
        tm["scene"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        scan = sample_scan(scene, s.world_cfg.scan, seed=job.seed).points
        cloud = voxel_downsample(scan, s.ds_cfg.cloud_voxel)
        tm["scan"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        rng = np.random.default_rng(np.random.SeedSequence([job.seed, job.index, 7]))
        records = s.source.motions(scene, job.motions, rng)
        tm["motion"] = time.perf_counter() - t0
        if s.prior is not None:
            t0 = time.perf_counter()
            records = [dataclasses.replace(r, body_latent=encode_latents(s.prior, r.body_pose)) for r in records]
            tm["latent"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        perception: list[Optional[dict]] = [None] * len(records)
        if job.precompute_perception:
            perception = scene_perception(cloud, records, s.ds_cfg, s.perception_cfg)
        tm["perception"] = time.perf_counter() - t0
        return SceneResult(job, scene.scene_id, scene.to_json(), cloud, records, perception, tm, len(scan))


# ------------------------------------------------------------------ worker processes
class _RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker process (set as its cause)."""

    def __str__(self) -> str:
        return self.args[0]


def _picklable(exc: BaseException) -> BaseException:
    """``exc`` when it survives pickling (to be raised as itself in the main process), else a RuntimeError."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 - any unpicklable exception
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _serve(setup: GenerationSetup, jobs, results) -> None:
    """Body of one worker process: set up once, then run jobs until the ``None`` sentinel.

    Puts ``(position, result, None)`` or ``(position, exception, traceback text)`` on ``results``
    (position -1: the set-up failed)."""
    try:
        worker = SceneWorker(setup)
    except Exception as exc:  # noqa: BLE001 - reported by the main process
        results.put((-1, GenerationSetupError(f"worker setup failed: {type(exc).__name__}: {exc}"),
                     traceback.format_exc()))
        return
    for position, job in iter(jobs.get, None):
        try:
            results.put((position, worker.run(job), None))
        except Exception as exc:  # noqa: BLE001 - re-raised by the main process
            results.put((position, _picklable(exc), traceback.format_exc()))


class ScenePool:
    """``workers`` spawned processes, each holding one :class:`SceneWorker` of ``setup``.

    Use as a context manager; :meth:`imap` yields the results in job order and
    raises the first exception a job raised (its worker's traceback as the
    cause), or an error naming the exit code when a worker process dies."""

    def __init__(self, setup: GenerationSetup, workers: int) -> None:
        if workers < 1:
            raise GenerationSetupError(f"workers must be >= 1, got {workers}")
        ctx = mp.get_context("spawn")
        self._jobs = ctx.Queue()
        self._results = ctx.Queue()
        self._procs = [ctx.Process(target=_serve, args=(setup, self._jobs, self._results), daemon=True,
                                   name=f"demos-scene-worker-{k}") for k in range(workers)]
        for p in self._procs:
            p.start()

    def __enter__(self) -> "ScenePool":
        return self

    def __exit__(self, exc_type, *_) -> None:
        self.close(terminate=exc_type is not None)

    def _next_result(self):
        """The next message of any worker; raises when a worker died without one."""
        while True:
            try:
                return self._results.get(timeout=_POLL_S)
            except queue.Empty:
                failed = [p for p in self._procs if p.exitcode not in (None, 0)]
                if failed or all(p.exitcode is not None for p in self._procs):
                    p = (failed or self._procs)[0]
                    raise GenerationSetupError(
                        f"scene worker process {p.name} exited with code {p.exitcode} before "
                        "finishing its jobs (out of memory, or killed)") from None

    def imap(self, jobs: Sequence[SceneJob]) -> Iterator[SceneResult]:
        """Run ``jobs``; yield their results in the order of ``jobs``."""
        for position, job in enumerate(jobs):
            self._jobs.put((position, job))
        for _ in self._procs:
            self._jobs.put(None)
        done: dict[int, SceneResult] = {}
        for position in range(len(jobs)):
            while position not in done:
                got, value, tb = self._next_result()
                if tb is not None:
                    raise value from _RemoteTraceback(tb)
                done[got] = value
            yield done.pop(position)

    def close(self, terminate: bool = False) -> None:
        """Stop the workers: at once with ``terminate`` (after an error), else once they
        finished their jobs (those still running 5 s later are terminated)."""
        for p in self._procs:
            if not terminate:
                p.join(timeout=5.0)
            if p.is_alive():
                p.terminate()
                p.join()


def run_scene_jobs(setup: GenerationSetup, jobs: Sequence[SceneJob], workers: int) -> Iterator[SceneResult]:
    """Results of ``jobs`` in job order: made in this process (``workers`` = 1) or by a
    :class:`ScenePool` of ``workers`` processes."""
    if workers < 1:
        raise GenerationSetupError(f"workers must be >= 1, got {workers}")
    if workers == 1:
        worker = SceneWorker(setup)
        for job in jobs:
            yield worker.run(job)
        return
    with ScenePool(setup, workers) as pool:
        yield from pool.imap(jobs)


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
    out = {"python": platform.python_version(), "numpy": np.__version__, "format": fmt.FORMAT_VERSION}
    for mod in ("torch", "scipy", "open3d", "smplx"):
        try:
            out[mod] = __import__(mod).__version__
        except Exception:  # noqa: BLE001 - optional: report what is importable
            out[mod] = None
    out["demos_ros"] = getattr(demos_ros, "__version__", None)
    try:
        repo = Path(__file__).resolve().parents[3]
        out["git_commit"] = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                                           text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = None
    return out


def _asdict(cfg) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


@dataclass
class WriteTally:
    """What the main process counts while it writes scene results."""

    stage_s: Counter = field(default_factory=Counter)   # CPU seconds per stage, summed over workers
    scan_points: list[int] = field(default_factory=list)  # scan points of every scene
    samples: int = 0                                       # samples written so far


def write_scene(writer: DatasetWriter, res: SceneResult, tally: WriteTally) -> None:
    """Store one scene result (its cloud, motions and maps) and count it in ``tally``."""
    t0 = time.perf_counter()
    si = writer.add_scene(res.scene_id, res.job.kind, res.job.seed, res.job.split, res.cloud, res.scene_json)
    for rec, per in zip(res.records, res.perception):
        tally.samples += writer.add_motion(si, rec, per)
    tally.stage_s.update(res.timings)
    tally.stage_s["write"] += time.perf_counter() - t0
    tally.scan_points.append(res.scan_points)


def generate_dataset(out_dir: str | Path, num_scenes: int, motions_per_scene: int, seed: int = 0,
                     workers: int = 2, source: str = "generator", cfg: DatasetConfig = DatasetConfig(),
                     world_cfg: WorldConfig = WorldConfig(), perception_cfg: PerceptionConfig = PerceptionConfig(),
                     generator: Optional[MotionGenerator] = None, overwrite: bool = False, progress: bool = True,
                     on_scene: Optional[Callable[[SceneResult], None]] = None, balance_states: bool = False) -> dict:
    """Generate the dataset into ``out_dir``; returns the manifest (also written to manifest.json).

    ``source`` names the motion source (:data:`MOTION_SOURCES`); ``"generator"`` needs
    ``generator``, built by the caller (e.g. ``MotionGenerator.from_config()``).  The
    configs are the caller's typed objects (the dataclass defaults when omitted).
    ``balance_states``: the generator's programs are picked to reach ``cfg.balance_lying``
    and ``cfg.balance_sitting`` (:mod:`demos_ros.core.dataset.balance`).
    """
    t_start = time.perf_counter()
    if workers < 1:
        raise GenerationSetupError(f"workers must be >= 1, got {workers}")
    jobs = plan_jobs(num_scenes, motions_per_scene, seed, cfg, source)
    setup = generation_setup(source, cfg, world_cfg, perception_cfg, generator,
                             balance_states)                      # a bad source/prior fails here
    versions = _versions()              # of the code that starts the run
    pshape = (perception_cfg.L1, perception_cfg.L2, perception_cfg.M) if cfg.precompute_perception else None
    has_latent = setup.prior is not None
    writer = DatasetWriter(out_dir, cfg, has_latent=has_latent, perception_shape=pshape, overwrite=overwrite)
    tally = WriteTally()
    bar = tqdm(total=len(jobs), desc="scenes", unit="scene", disable=not progress) if tqdm else None
    t_pool = time.perf_counter()
    for res in run_scene_jobs(setup, jobs, workers):
        write_scene(writer, res, tally)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(samples=tally.samples, rate=f"{tally.samples / (time.perf_counter() - t_start):.0f}/s")
        if on_scene is not None:
            on_scene(res)
    t_pool = time.perf_counter() - t_pool
    if bar is not None:
        bar.close()
    t0 = time.perf_counter()
    writer.close()
    tally.stage_s["write"] += time.perf_counter() - t0
    wall = time.perf_counter() - t_start
    counts = writer.counts()
    total = sum(c["samples"] for c in counts.values())
    manifest = {
        "format": fmt.FORMAT_NAME, "version": fmt.FORMAT_VERSION,
        "seed": seed, "scenes": num_scenes, "motions_per_scene": motions_per_scene,
        "workers": workers, "motion_source": source, "has_latent": has_latent, "balance_states": balance_states,
        "counts": counts,
        "samples_total": total,
        "config": {"dataset": _asdict(cfg), "world": _asdict(world_cfg), "perception": _asdict(perception_cfg)},
        "versions": versions,
        "timings": {
            "wall_s": wall, "pool_s": t_pool,
            # summed over workers (CPU seconds of each stage), so they may exceed the wall time
            "stage_s": {k: float(v) for k, v in sorted(tally.stage_s.items())},
            "samples_per_s": total / wall if wall > 0 else None,
            "train_samples_per_s": counts["train"]["samples"] / wall if wall > 0 else None,
        },
        "scan_points_mean": float(np.mean(tally.scan_points)) if tally.scan_points else 0.0,
        "cloud_points_mean": float(np.mean([s["points"] for s in writer.scenes])) if writer.scenes else 0.0,
        "argv": sys.argv,
    }
    (Path(out_dir) / fmt.MANIFEST_FILE).write_text(json.dumps(manifest, indent=1))
    return manifest


def state_mix(manifest: dict) -> dict[str, float]:
    """Share of the samples of all splits per state (by the state of each sample's start frame)."""
    total: Counter = Counter()
    for c in manifest["counts"].values():
        total.update(c["samples_per_state"])
    n = max(sum(total.values()), 1)
    return {k: total[k] / n for k in ("idle", "locomotion", "sitting", "lying")}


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
    mix = state_mix(manifest)
    lines.append("state mix (samples, all splits): " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in mix.items())
                 + (" (programs balanced)" if manifest.get("balance_states") else ""))
    tm = manifest["timings"]
    stages = ", ".join(f"{k} {v:.1f}" for k, v in tm["stage_s"].items())
    lines.append(f"time: {tm['wall_s']:.1f} s wall; {manifest['samples_total']} samples -> "
                 f"{tm['samples_per_s']:.1f} samples/s ({tm['train_samples_per_s']:.1f} train samples/s); "
                 f"stage CPU s: {stages}")
    return lines
