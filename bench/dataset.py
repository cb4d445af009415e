"""Benchmark of dataset generation and loading (unified samples, paper §4.1).

    .venv/bin/python bench/dataset.py [--json PATH] [--scenes 40] [--motions-per-scene 8]
                                      [--source synthetic|generator] [--target]

Measures, in one run:

* generation of N scenes x M motions with 1 worker (the baseline) and with
  2 workers (the CLI default), samples per second and the speed-up;
* with ``--target``: one 2-worker run sized for >= 10 000 training samples,
  timed against the issue's 15-minute budget;
* loading: samples per second through the PyTorch ``Dataset`` with
  DataLoader ``num_workers`` 0 and 2, with and without the cloud crop around
  the start (``crop_points`` of ``config/dataset.yaml``, 20 000);
* disk bytes per sample of the stored format against materialised windows
  (every sample's 61 frames stored on their own);
* a profile: CPU seconds per stage (scene, scan, motion, perception, write)
  and cProfile's top functions of one scene job (run by the dataset's own
  ``SceneWorker``).

The config files are read once here (``--config``, default the shipped
``config/*.yaml``) and passed down typed, the motion generator built once.

``--source synthetic`` uses the kinematic test walks of
``demos_ros.core.dataset.synthetic`` (it measures the dataset part alone);
``--source generator`` uses the project's motion generator.  Numbers come
from a shared 2-core machine and are noisy (±30 % between runs).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import cProfile
import io
import json
import math
import pstats
import shutil
import sys
import tempfile
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a source checkout

import torch  # noqa: E402

from demos_ros.core.dataset.cli import generator_for  # noqa: E402
from demos_ros.core.dataset.config import DatasetConfig  # noqa: E402
from demos_ros.core.dataset.generate import (  # noqa: E402
    SceneWorker, generate_dataset, generation_setup, plan_jobs, summary_lines,
)
from demos_ros.core.dataset.torch_dataset import DemosDataset  # noqa: E402
from demos_ros.core.perception import PerceptionConfig  # noqa: E402
from demos_ros.core.world.config import WorldConfig  # noqa: E402

TARGET_TRAIN_SAMPLES = 10_000
TARGET_SECONDS = 15 * 60


def dir_bytes(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


class Settings:
    """The configs of every run, read once from the config files, and the motion generator."""

    def __init__(self, paths, source: str) -> None:
        self.source = source
        self.ds = DatasetConfig.from_config(paths)
        self.world = WorldConfig.from_config(paths)
        self.perception = PerceptionConfig.from_config(paths)
        self.generator = generator_for(source, paths)


def gen(out: Path, scenes: int, motions: int, workers: int, st: Settings, seed: int) -> dict:
    if out.exists():
        shutil.rmtree(out)
    return generate_dataset(out, scenes, motions, seed=seed, workers=workers, source=st.source, cfg=st.ds,
                            world_cfg=st.world, perception_cfg=st.perception, generator=st.generator,
                            progress=False)


def load_rate(root: Path, workers: int, crop: int, n_max: int = 2000) -> dict:
    ds = DemosDataset(root, "train", crop_points=crop)
    n = min(len(ds), n_max)
    sub = torch.utils.data.Subset(ds, range(n))
    loader = torch.utils.data.DataLoader(sub, batch_size=32, shuffle=False, num_workers=workers)
    t0 = time.perf_counter()
    count = sum(len(b["t0"]) for b in loader)
    dt = time.perf_counter() - t0
    return {"workers": workers, "crop_points": crop, "samples": count, "seconds": dt, "samples_per_s": count / dt}


def profile_one_scene(scenes: int, motions: int, st: Settings, seed: int) -> str:
    worker = SceneWorker(generation_setup(st.source, st.ds, st.world, st.perception, st.generator))
    job = plan_jobs(scenes, motions, seed, st.ds, st.source)[0]
    pr = cProfile.Profile()
    pr.enable()
    worker.run(job)
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("cumulative").print_stats(14)
    lines = [ln for ln in s.getvalue().splitlines() if ln.strip()]
    return "\n".join(lines[:32])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--motions-per-scene", type=int, default=8)
    ap.add_argument("--source", choices=("synthetic", "generator"), default="synthetic")
    ap.add_argument("--target", action="store_true", help="also generate >= 10 000 training samples (2 workers)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, default=None, help="keep the 2-worker dataset in this directory")
    ap.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    st = Settings(a.config, a.source)
    tmp = Path(tempfile.mkdtemp(prefix="demos_bench_dataset_"))
    res: dict = {"source": a.source, "scenes": a.scenes, "motions_per_scene": a.motions_per_scene,
                 "cpu_count": os.cpu_count()}
    try:
        m1 = gen(tmp / "w1", a.scenes, a.motions_per_scene, 1, st, a.seed)
        out2 = a.keep if a.keep is not None else tmp / "w2"
        m2 = gen(out2, a.scenes, a.motions_per_scene, 2, st, a.seed)
        res["generate"] = {
            "workers_1": {"wall_s": m1["timings"]["wall_s"], "samples": m1["samples_total"],
                          "train_samples": m1["counts"]["train"]["samples"],
                          "samples_per_s": m1["timings"]["samples_per_s"], "stage_s": m1["timings"]["stage_s"]},
            "workers_2": {"wall_s": m2["timings"]["wall_s"], "samples": m2["samples_total"],
                          "train_samples": m2["counts"]["train"]["samples"],
                          "samples_per_s": m2["timings"]["samples_per_s"], "stage_s": m2["timings"]["stage_s"]},
        }
        res["generate"]["speedup_2_vs_1"] = m2["timings"]["samples_per_s"] / m1["timings"]["samples_per_s"]
        tr_rate = m2["timings"]["train_samples_per_s"]
        res["projected_s_for_10k_train"] = TARGET_TRAIN_SAMPLES / tr_rate if tr_rate else math.inf
        res["summary_2_workers"] = summary_lines(m2)
        # storage
        n = m2["samples_total"]
        stored = dir_bytes(out2)
        K = m2["config"]["dataset"]["horizon"]
        per_frame = 4 * (3 + 6 + 63 + 24 + 3)                       # t, r6, pose, hand, phase/omega/state
        res["disk"] = {"bytes_total": stored, "bytes_per_sample": stored / max(n, 1),
                       "materialised_bytes_per_sample": (K + 1) * per_frame,
                       "ratio": (K + 1) * per_frame / (stored / max(n, 1))}
        # loading
        res["load"] = [load_rate(out2, w, c) for w in (0, 2) for c in (0, st.ds.crop_points)]
        if a.target:
            per_scene = m2["counts"]["train"]["samples"] / max(1, m2["counts"]["train"]["scenes"])
            need = math.ceil(TARGET_TRAIN_SAMPLES / per_scene / (1 - st.ds.test_fraction) * 1.08)
            mt = gen(tmp / "target", need, a.motions_per_scene, 2, st, a.seed + 1)
            res["target"] = {"scenes": need, "wall_s": mt["timings"]["wall_s"],
                             "train_samples": mt["counts"]["train"]["samples"],
                             "test_samples": mt["counts"]["test"]["samples"],
                             "within_budget": bool(mt["timings"]["wall_s"] <= TARGET_SECONDS
                                                   and mt["counts"]["train"]["samples"] >= TARGET_TRAIN_SAMPLES),
                             "summary": summary_lines(mt)}
        res["profile_one_scene"] = profile_one_scene(a.scenes, a.motions_per_scene, st, a.seed)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    g = res["generate"]
    print(f"dataset generation, source={a.source}, {a.scenes} scenes x {a.motions_per_scene} motions "
          f"(shared {os.cpu_count()}-core machine, noisy)")
    print(f"{'run':12} {'wall s':>8} {'samples':>8} {'train':>7} {'samples/s':>10}")
    for k in ("workers_1", "workers_2"):
        r = g[k]
        print(f"{k:12} {r['wall_s']:8.1f} {r['samples']:8d} {r['train_samples']:7d} {r['samples_per_s']:10.1f}")
    print(f"speed-up 2 workers vs 1 (baseline): {g['speedup_2_vs_1']:.2f}x")
    print(f"projected time for {TARGET_TRAIN_SAMPLES} training samples (2 workers): "
          f"{res['projected_s_for_10k_train']:.0f} s (budget {TARGET_SECONDS} s)")
    if "target" in res:
        t = res["target"]
        print(f"target run: {t['scenes']} scenes, {t['train_samples']} train samples in {t['wall_s']:.0f} s -> "
              f"{'within' if t['within_budget'] else 'NOT within'} the 15-minute budget")
    d = res["disk"]
    print(f"disk: {d['bytes_per_sample']:.0f} B/sample stored vs {d['materialised_bytes_per_sample']} B/sample "
          f"materialised windows ({d['ratio']:.1f}x smaller)")
    print(f"{'load':12} {'workers':>7} {'crop':>6} {'samples/s':>10}")
    for r in res["load"]:
        print(f"{'DataLoader':12} {r['workers']:7d} {r['crop_points']:6d} {r['samples_per_s']:10.0f}")
    print("profile, CPU seconds per stage (2 workers, summed):",
          ", ".join(f"{k} {v:.1f}" for k, v in g["workers_2"]["stage_s"].items()))
    print("profile, one scene job (cProfile, cumulative):")
    print(res["profile_one_scene"])
    print(json.dumps({k: v for k, v in res.items() if k != "profile_one_scene"}, indent=1))
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
