"""`python -m demos_ros.core.train prior`: files, resume, errors, and the dataset's body_latent written with it."""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from demos_ros.core.body.prior import PriorTrainConfig, VPoser
from demos_ros.core.config import ConfigError
from demos_ros.core.constants import BODY_LATENT_DIM, HORIZON, NUM_BODY_JOINTS
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset
from demos_ros.core.train import cli
from demos_ros.core.train.config import TrainConfig

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1"}

TINY = """train:
  prior:
    epochs: {epochs}
    batch_size: 32
    num_neurons: 16
    checkpoint_every: 1
"""


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    """Two scenes (one train, one test) of one short synthetic motion each."""
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("train") / "ds"
    cfg = DatasetConfig(motion_seconds=4.0, test_fraction=0.5)
    generate_dataset(out, num_scenes=2, motions_per_scene=1, seed=3, workers=1, source="synthetic", cfg=cfg,
                     progress=False)
    return out


def _config(tmp_path, epochs=2, text=None):
    p = tmp_path / f"train_{epochs}.yaml"
    p.write_text(text if text is not None else TINY.format(epochs=epochs))
    return p


def _train(ds, out, config, *extra):
    return cli.main(["prior", "--dataset", str(ds), "--out", str(out), "--config", str(config), "--quiet", *extra])


def test_train_config_holds_the_paper_values():
    cfg = TrainConfig.from_config()
    assert (cfg.goalnet.lr, cfg.routenet.lr, cfg.posenet.lr) == (1e-3, 1e-3, 1e-3)   # PoseNet: README "Training"
    assert {cfg.goalnet.optimizer, cfg.routenet.optimizer, cfg.posenet.optimizer} == {"adam"}
    assert cfg.goalnet.epochs == cfg.routenet.epochs == cfg.posenet.epochs == 20
    assert cfg.prior == PriorTrainConfig.from_config() and cfg.prior.latent_dim == BODY_LATENT_DIM


def test_the_prior_settings_live_in_train_prior(tmp_path):
    p = _config(tmp_path, text="train:\n  prior:\n    epochs: 7\n")
    assert PriorTrainConfig.from_config([p]).epochs == 7 == TrainConfig.from_config([p]).prior.epochs
    assert PriorTrainConfig.from_config([p], epochs=9).epochs == 9


def test_a_network_section_must_state_its_learning_rate(tmp_path):
    p = _config(tmp_path, text="train:\n  posenet:\n    epochs: 3\n")
    with pytest.raises(ConfigError, match="lr"):
        TrainConfig.from_config([p])


def test_cli_trains_a_tiny_prior_and_writes_its_files(tiny_dataset, tmp_path):
    out = tmp_path / "ck"
    p = subprocess.run([sys.executable, "-m", "demos_ros.core.train", "prior", "--dataset", str(tiny_dataset),
                        "--out", str(out), "--config", str(_config(tmp_path, epochs=2))],
                       capture_output=True, text=True, timeout=300, env=ENV, cwd=REPO)
    assert p.returncode == 0, p.stderr
    assert "joint angle error" in p.stdout
    for name in ("prior.pt", "prior.last.pt", "prior_losses.csv", "prior_losses.json", "prior_losses.png",
                 "prior_eval.json"):
        assert (out / name).is_file(), name
    assert (out / "prior_losses.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(open(out / "prior_losses.csv")))
    assert [float(r["epoch"]) for r in rows] == [0.0, 1.0]
    assert {"loss", "kl", "geodesic", "matrot", "val_loss"} <= set(rows[0])
    history = json.loads((out / "prior_losses.json").read_text())["history"]
    assert [h["loss"] for h in history] == pytest.approx([float(r["loss"]) for r in rows])
    ev = json.loads((out / "prior_eval.json").read_text())
    assert ev["split"] == "test" and ev["frames"] == len(_test_poses(tiny_dataset))
    assert ev["joint_angle_deg_mean"] > 0 and ev["mpjpe_mm_mean"] > 0 and ev["mpjpe_joints"] == 1 + NUM_BODY_JOINTS
    # both files are what VPoser.from_checkpoint reads (the path real VPoser v2 weights take)
    a, b = VPoser.from_checkpoint(out / "prior.pt"), VPoser.from_checkpoint(out / "prior.last.pt")
    assert a.num_neurons == 16 and a.latent_dim == BODY_LATENT_DIM
    for k, v in a.state_dict().items():
        torch.testing.assert_close(v, b.state_dict()[k], rtol=0, atol=0)


def _test_poses(ds):
    r = DatasetReader(ds)
    return np.concatenate([np.asarray(sh["frame_body_pose"]) for sh, e in zip(r.shards, r.index["shards"])
                           if e["split"] == "test"])


def test_resume_continues_as_the_uninterrupted_run(tiny_dataset, tmp_path):
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert _train(tiny_dataset, whole, _config(tmp_path, epochs=3)) == 0
    assert _train(tiny_dataset, parts, _config(tmp_path, epochs=1)) == 0
    assert _train(tiny_dataset, parts, _config(tmp_path, epochs=3), "--resume") == 0
    a = VPoser.from_checkpoint(whole / "prior.pt").state_dict()
    b = VPoser.from_checkpoint(parts / "prior.pt").state_dict()
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, msg=k)
    ha = json.loads((whole / "prior_losses.json").read_text())["history"]
    hb = json.loads((parts / "prior_losses.json").read_text())["history"]
    assert len(ha) == len(hb) == 3
    for ra, rb in zip(ha, hb):
        assert {k: v for k, v in ra.items() if k != "seconds"} == {k: v for k, v in rb.items() if k != "seconds"}


def test_refusals_are_clear(tiny_dataset, tmp_path, caplog):
    out = tmp_path / "ck"
    cfg = _config(tmp_path, epochs=1)
    assert _train(tiny_dataset, out, cfg, "--resume") == 2
    assert "nothing to resume" in caplog.text
    assert _train(tiny_dataset, out, cfg) == 0
    assert _train(tiny_dataset, out, cfg) == 2                     # a finished run is not overwritten
    assert "pass --resume" in caplog.text
    other = _config(tmp_path, text=TINY.format(epochs=2).replace("num_neurons: 16", "num_neurons: 8"))
    assert _train(tiny_dataset, out, other, "--resume") == 2      # another architecture cannot resume it
    assert "other settings" in caplog.text and "num_neurons" in caplog.text


@pytest.mark.parametrize("text, message", [
    ("train:\n  prior:\n    lr: -1.0\n", "lr"),
    ("train:\n  prior:\n    epochz: 3\n", "unknown key"),
    ("train:\n  device: tpu\n", "device"),
])
def test_a_bad_config_value_is_a_clear_error(tiny_dataset, tmp_path, caplog, text, message):
    assert _train(tiny_dataset, tmp_path / "ck", _config(tmp_path, text=text)) == 2
    assert message in caplog.text and "train" in caplog.text
    assert not (tmp_path / "ck").exists()


def test_a_missing_dataset_is_a_clear_error(tmp_path):
    p = subprocess.run([sys.executable, "-m", "demos_ros.core.train", "prior", "--dataset", str(tmp_path / "nope"),
                        "--out", str(tmp_path / "ck")], capture_output=True, text=True, timeout=120, env=ENV, cwd=REPO)
    assert p.returncode == 2
    assert "no dataset there" in p.stderr and str(tmp_path / "nope") in p.stderr and "Traceback" not in p.stderr


def test_dataset_body_latent_is_written_with_the_trained_prior(tiny_dataset, tmp_path):
    """dataset generate --prior-checkpoint CKPT/prior.pt stores θp; the reader and DemosDataset return it."""
    ck = tmp_path / "ck"
    assert _train(tiny_dataset, ck, _config(tmp_path, epochs=1)) == 0
    out = tmp_path / "latent_ds"
    p = subprocess.run([sys.executable, "-m", "demos_ros.core.dataset", "generate", "--out", str(out), "--scenes", "1",
                        "--motions-per-scene", "1", "--seed", "7", "--workers", "1", "--motions", "synthetic",
                        "--motion-seconds", "4", "--prior-checkpoint", str(ck / "prior.pt"), "--quiet"],
                       capture_output=True, text=True, timeout=300, env=ENV, cwd=REPO)
    assert p.returncode == 0, p.stderr
    reader = DatasetReader(out)
    assert reader.has_latent
    prior = VPoser.from_checkpoint(ck / "prior.pt")
    motion = reader.motion(0, 0)
    with torch.no_grad():
        mu = prior.encode(torch.from_numpy(motion.body_pose)).mean                # (T, 32)
    torch.testing.assert_close(torch.from_numpy(motion.body_latent), mu, atol=1e-5, rtol=1e-5)
    split = "train" if len(reader.split_index("train")) else "test"
    ds = DemosDataset(out, split)
    s = ds[len(ds) - 1]
    assert s["latent0"].shape == (BODY_LATENT_DIM,) and s["latent"].shape == (HORIZON, BODY_LATENT_DIM)
    with torch.no_grad():
        torch.testing.assert_close(s["latent"], prior.encode(s["pose"]).mean, atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(s["latent0"], prior.encode(s["pose0"][None]).mean[0], atol=1e-5, rtol=1e-5)
    # a checkpoint that is not there is one clear line, not a traceback
    p = subprocess.run([sys.executable, "-m", "demos_ros.core.dataset", "generate", "--out", str(tmp_path / "x"),
                        "--scenes", "1", "--motions-per-scene", "1", "--workers", "1", "--motions", "synthetic",
                        "--motion-seconds", "4", "--prior-checkpoint", str(tmp_path / "missing.pt"), "--quiet"],
                       capture_output=True, text=True, timeout=300, env=ENV, cwd=REPO)
    assert p.returncode == 2 and "missing.pt" in p.stderr and "Traceback" not in p.stderr
