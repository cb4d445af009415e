"""torchrun with 2 CPU processes (gloo): the prior trains, both ranks end with the same weights."""
import json

import torch

from demos_ros.core.body.prior import VPoser
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.train.loop import weights_digest
from torchrun import train_two_processes


def test_two_gloo_processes_train_the_prior_and_agree(tmp_path):
    torch.set_num_threads(1)
    ds = tmp_path / "ds"
    generate_dataset(ds, num_scenes=2, motions_per_scene=1, seed=3, workers=1, source="synthetic",
                     cfg=DatasetConfig(motion_seconds=4.0, test_fraction=0.5), progress=False)
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("train:\n  device: cpu\n  prior:\n    epochs: 2\n    batch_size: 16\n    num_neurons: 16\n")
    out = tmp_path / "ck"
    p = train_two_processes("prior", "--dataset", str(ds), "--out", str(out), "--config", str(cfg), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    losses = json.loads((out / "prior_losses.json").read_text())
    assert losses["world_size"] == 2 and len(losses["history"]) == 2
    digests = losses["replica_digests"]
    assert len(digests) == 2 and digests[0] == digests[1]          # every rank ended with rank 0's weights
    saved = VPoser.from_checkpoint(out / "prior.pt")
    assert weights_digest(saved) == digests[0]                      # and that is what was saved
    assert json.loads((out / "prior_eval.json").read_text())["world_size"] == 2
