"""Dataset generation (manifest, CLI, 2 workers) and the PyTorch Dataset on a generated shard."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset, plan_jobs
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset

REPO = Path(__file__).resolve().parents[1]
K = 60
P = 512   # cloud crop size for the tests


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("gen") / "ds"
    cfg = DatasetConfig(motion_seconds=6.0, test_fraction=0.34)
    manifest = generate_dataset(out, num_scenes=3, motions_per_scene=2, seed=5, workers=1, source="synthetic",
                                cfg=cfg, progress=False)
    return out, manifest


def test_manifest_content(generated):
    out, m = generated
    on_disk = json.loads((out / "manifest.json").read_text())
    assert on_disk["seed"] == m["seed"] == 5
    assert m["scenes"] == 3 and m["motions_per_scene"] == 2 and m["motion_source"] == "synthetic"
    assert m["config"]["dataset"]["horizon"] == K and m["config"]["dataset"]["stride"] == 5
    assert "world" in m["config"] and "perception" in m["config"]
    for key in ("python", "numpy", "torch", "format"):
        assert m["versions"][key]
    assert m["timings"]["wall_s"] > 0 and m["timings"]["samples_per_s"] > 0
    assert set(m["timings"]["stage_s"]) >= {"scene", "scan", "motion", "write"}
    r = DatasetReader(out)
    for split in ("train", "test"):
        c = m["counts"][split]
        assert c["samples"] == len(r.split_index(split))
        assert sum(c["samples_per_state"].values()) == c["samples"]
    assert m["counts"]["train"]["scenes"] == 2 and m["counts"]["test"]["scenes"] == 1
    assert m["samples_total"] == m["counts"]["train"]["samples"] + m["counts"]["test"]["samples"]


def test_generation_is_deterministic_and_split_by_scene(generated):
    cfg = DatasetConfig(motion_seconds=6.0, test_fraction=0.34)
    jobs = plan_jobs(3, 2, 5, cfg, "synthetic")
    assert [j.seed for j in jobs] == [j.seed for j in plan_jobs(3, 2, 5, cfg, "synthetic")]
    out, _ = generated
    r = DatasetReader(out)
    assert [s["seed"] for s in r.scenes] == [j.seed for j in jobs]
    assert [s["split"] for s in r.scenes] == [j.split for j in jobs]
    ids = {sp: {s["id"] for s in r.scenes if s["split"] == sp} for sp in ("train", "test")}
    assert ids["train"] and ids["test"] and not ids["train"] & ids["test"]


def _check_item(item, r: DatasetReader, batch=None):
    lead = () if batch is None else (batch,)
    shapes = {"t0": (3,), "r0": (6,), "betas": (10,), "pose0": (21, 3), "hand0": (2, 12), "goal_t": (3,),
              "goal_r": (6,), "route_t": (K, 3), "route_r": (K, 6), "pose": (K, 21, 3), "hand": (K, 2, 12),
              "state": (K,), "phase": (K,), "omega": (K,), "cloud": (P, 3), "cloud_mask": (P,),
              "scene": (), "state0": ()}
    for key, shape in shapes.items():
        assert tuple(item[key].shape) == lead + shape, key
    assert item["route_t"].dtype == torch.float32 and item["state"].dtype == torch.int64
    assert item["cloud_mask"].dtype == torch.bool


def test_dataset_item_and_cloud_crop(generated):
    out, _ = generated
    ds = DemosDataset(out, "train", crop_points=P)
    r = ds.reader
    assert len(ds) == len(r.split_index("train")) > 0
    item = ds[len(ds) // 2]
    _check_item(item, r)
    # the crop holds the P stored points nearest to the start pelvis, nearest first
    cloud = np.asarray(r.scene_cloud(int(item["scene"])))
    t0 = item["t0"].numpy().astype(np.float64)
    d_all = np.sort(np.linalg.norm(cloud - t0, axis=1))
    d_crop = np.linalg.norm(item["cloud"].numpy() - t0, axis=1)
    assert item["cloud_mask"].all()
    assert np.all(np.diff(d_crop) >= -1e-5)
    np.testing.assert_allclose(d_crop, d_all[:P], atol=1e-4)
    # future route continues from the current pelvis (a synthetic walk moves < 5 cm per frame)
    step = np.linalg.norm(item["route_t"][0].numpy() - t0)
    assert step < 0.05
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_dataset_perception_on_the_fly(generated):
    out, _ = generated
    ds = DemosDataset(out, "test", perception="compute")
    item = ds[0]
    assert item["sap"].shape == (36, 18) and item["bep"].shape == (41, 41)
    assert item["sap_mask"].any() and item["bep_mask"].any()
    with pytest.raises(Exception, match="stores no SAP/BEP"):
        DemosDataset(out, "test", perception="stored")


@pytest.mark.parametrize("workers", [0, 2])
def test_dataloader_workers(generated, workers):
    out, _ = generated
    ds = DemosDataset(out, "train", crop_points=P)
    loader = DataLoader(ds, batch_size=4, shuffle=False, num_workers=workers)
    batches = list(loader)
    assert sum(len(b["t0"]) for b in batches) == len(ds)
    _check_item(batches[0], ds.reader, batch=len(batches[0]["t0"]))
    first = ds[0]
    for key in ("t0", "route_t", "pose", "cloud"):
        torch.testing.assert_close(batches[0][key][0], first[key])


def test_cli_info(generated, capsys):
    from demos_ros.core.dataset.cli import main

    out, m = generated
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"{m['counts']['train']['samples']:8d}" in text and "horizon 60 frames, stride 5" in text
    assert main(["info", str(out.parent)]) == 2            # not a dataset directory


def test_cli_generate_with_two_workers(tmp_path):
    out = tmp_path / "cli_ds"
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "demos_ros.core.dataset", "generate", "--out", str(out), "--scenes", "2",
           "--motions-per-scene", "1", "--seed", "3", "--workers", "2", "--motions", "synthetic", "--quiet",
           "--motion-seconds", "4"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env, cwd=REPO)
    assert p.returncode == 0, p.stderr
    assert "samples/s" in p.stdout and "train" in p.stdout and "locom." in p.stdout
    m = json.loads((out / "manifest.json").read_text())
    assert m["workers"] == 2
    r = DatasetReader(out)
    assert len(r.scenes) == 2
    # the same seed with one worker writes the same samples
    out1 = tmp_path / "cli_ds1"
    generate_dataset(out1, 2, 1, 3, workers=1, source="synthetic", cfg=DatasetConfig(motion_seconds=4.0),
                     progress=False)
    r1 = DatasetReader(out1)
    assert len(r1.split_index("train")) == len(r.split_index("train"))
    a, b = r.sample("train", 0), r1.sample("train", 0)
    for key in ("t0", "route_t", "goal_t"):
        np.testing.assert_array_equal(a[key], b[key])
    # a second run into the same directory is refused with a clear message
    p2 = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env, cwd=REPO)
    assert p2.returncode == 2 and "already holds a dataset" in p2.stderr


def test_prior_latents_and_stored_perception(tmp_path):
    """With a pose prior every frame also stores theta_p (the encoder mean); with
    precompute_perception the stored SAP/BEP maps equal the maps computed on the fly."""
    from demos_ros.core.body.prior import VPoser

    torch.manual_seed(0)
    ckpt = VPoser().eval().save(tmp_path / "prior.pt")
    cfg = DatasetConfig(motion_seconds=4.0, test_fraction=0.0, prior_checkpoint=str(ckpt),
                        precompute_perception=True)
    out = tmp_path / "ds"
    m = generate_dataset(out, 1, 1, seed=2, workers=1, source="synthetic", cfg=cfg, progress=False)
    assert m["has_latent"]
    stored = DemosDataset(out, "train", perception="stored")
    computed = DemosDataset(out, "train", perception="compute")
    assert stored.reader.has_latent and stored.reader.has_perception
    prior = VPoser.from_checkpoint(ckpt).eval()
    for i in (0, len(stored) - 1):
        a, b = stored[i], computed[i]
        assert a["latent0"].shape == (32,) and a["latent"].shape == (K, 32)
        with torch.no_grad():
            mu = prior.encode(a["pose"]).mean
        torch.testing.assert_close(a["latent"], mu, atol=1e-5, rtol=1e-5)
        for key in ("sap", "bep", "sap_mask", "bep_mask"):
            torch.testing.assert_close(a[key], b[key])


def test_motion_generator_source(tmp_path):
    """The CLI's default source: the project's motion generator, converted and windowed."""
    pytest.importorskip("demos_ros.core.procedural.generator")
    cfg = DatasetConfig(test_fraction=0.0, motion_program="walk")
    out = tmp_path / "gen"
    m = generate_dataset(out, 1, 1, seed=4, workers=1, source="generator", cfg=cfg, progress=False)
    assert m["motion_source"] == "generator" and m["counts"]["train"]["motions"] == 1
    r = DatasetReader(out)
    mo = r.motion(0, 0)
    assert mo.kind == "walk" and (mo.state == 1).any()
    loco = mo.state == 1
    assert np.all(mo.omega[loco] > 0) and np.all(mo.omega[~loco] == 0)
    n = len(r.split_index("train"))
    assert n == m["counts"]["train"]["samples"] > 0
    s = r.sample("train", 0)
    # the first sample stands before the walk: its goal is where the walk ends, far from the start
    assert np.linalg.norm(s["goal_t"][:2] - s["t0"][:2]) > 1.0
    assert s["goal_state"] == 0


def test_bad_prior_checkpoint_fails_fast(tmp_path):
    """A setup error is reported, with one worker and with a pool (no endless worker restarts)."""
    from demos_ros.core.body.prior import PriorCheckpointError

    cfg = DatasetConfig(motion_seconds=4.0, prior_checkpoint=str(tmp_path / "missing.pt"))
    for workers in (1, 2):
        with pytest.raises((PriorCheckpointError, FileNotFoundError, OSError)):
            generate_dataset(tmp_path / f"w{workers}", 2, 1, seed=0, workers=workers, source="synthetic",
                             cfg=cfg, progress=False)


def test_pool_worker_setup_error_is_raised_by_its_jobs():
    from demos_ros.core.dataset import generate as g
    from demos_ros.core.perception import PerceptionConfig
    from demos_ros.core.world.config import WorldConfig

    cfg = DatasetConfig()
    g._init_pool_worker(cfg, WorldConfig(), PerceptionConfig(), "no-such-source")
    job = plan_jobs(1, 1, 0, cfg, "no-such-source")[0]
    with pytest.raises(g.GenerationSetupError, match="worker setup failed.*no-such-source"):
        g.run_scene_job(job)
    g._WORKER.clear()
