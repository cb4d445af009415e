"""`python -m demos_ros.core.train goalnet|routenet|posenet|all`: checkpoints, curves, resume, errors."""
import csv
import dataclasses
import json

import pytest
import torch

from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.dataset.generate import generate_dataset
from demos_ros.core.nets.checkpoint import read_checkpoint
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet
from demos_ros.core.train import cli
from demos_ros.core.train.config import TrainConfig
from torchrun import train_two_processes

# Tiny widths for every network, 2 epochs, fp16 storage; the body model and perception as shipped.
TINY = """train:
  {section}:
    lr: 1.0e-3
    epochs: {epochs}
    batch_size: 8
    store_fp16: true
nets:
  scene:
    num_points: 32
    point_widths: [8]
    f_p_dim: 8
    sap_channels: [4]
    f_a_dim: 8
    bep_channels: [4, 4]
    f_b_dim: 8
  goal: {{cond_dim: 16, goal_feature: 16, latent_dim: 4, hidden: 16}}
  route: {{goal_feature: 16, hidden: [16]}}
  pose: {{route_feature: 8, latent_dim: 4, pose_feature: 16, hidden: 16, query_dim: 8, phase_hidden: 8,
          expert_hidden: [16]}}
  loss: {{vert_subset: 16}}
"""
PRIOR = """  prior:
    epochs: 1
    batch_size: 64
    num_neurons: 16
"""
CLASSES = {"goalnet": GoalNet, "routenet": RouteNet, "posenet": PoseNet}


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    """Two scenes (one train, one test) of one short synthetic motion each, SAP/BEP maps stored."""
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("nets") / "ds"
    cfg = DatasetConfig(motion_seconds=3.0, test_fraction=0.5, stride=10, precompute_perception=True)
    generate_dataset(out, num_scenes=2, motions_per_scene=1, seed=3, workers=1, source="synthetic", cfg=cfg,
                     progress=False)
    return out


def _config(tmp_path, name="all", epochs=2):
    sections = ["goalnet", "routenet", "posenet"] if name == "all" else [name]
    text = TINY.format(section=sections[0], epochs=epochs)
    for s in sections[1:]:
        text = text.replace("nets:\n", f"  {s}:\n    lr: 1.0e-3\n    epochs: {epochs}\n    batch_size: 8\n"
                                         "    store_fp16: true\nnets:\n")
    text = text.replace("nets:\n", PRIOR + "nets:\n")
    p = tmp_path / f"tiny_{name}_{epochs}.yaml"
    p.write_text(text)
    return p


def _train(cmd, ds, out, config, *extra):
    return cli.main([cmd, "--dataset", str(ds), "--out", str(out), "--config", str(config), "--quiet", *extra])


@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory):
    """`all` on the tiny set: the prior, then GoalNet, RouteNet, PoseNet into one directory."""
    tmp = tmp_path_factory.mktemp("all")
    out = tmp / "ck"
    assert _train("all", tiny_dataset, out, _config(tmp)) == 0
    return out


def test_all_trains_the_prior_then_every_network(trained):
    assert (trained / "prior.pt").is_file()
    for name, cls in CLASSES.items():
        net = cls.from_checkpoint(trained / f"{name}.pt")
        assert isinstance(net, cls) and not net.training
        ck = read_checkpoint(trained / f"{name}.pt")
        assert ck["dtype"] == "float16" and ck["config"].scene.num_points == 32
        rows = list(csv.DictReader(open(trained / f"{name}_losses.csv")))
        assert [int(float(r["epoch"])) for r in rows] == [0, 1]
        assert all(float(r["loss"]) > 0 and float(r["val_loss"]) > 0 for r in rows)
        assert (trained / f"{name}_losses.png").stat().st_size > 0
        assert json.loads((trained / f"{name}_losses.json").read_text())["name"] == name


def test_posenet_logs_every_term_of_l_pose(trained):
    rows = list(csv.DictReader(open(trained / "posenet_losses.csv")))
    for term in ("kl", "joint", "vert", "theta", "state", "phase"):
        assert float(rows[-1][term]) >= 0 and f"val_{term}" in rows[-1]


@pytest.mark.parametrize("name", ["goalnet", "routenet", "posenet"])
def test_each_subcommand_trains_and_its_checkpoint_loads(name, trained, tiny_dataset, tmp_path):
    out = tmp_path / "ck"
    extra = ["--prior", str(trained / "prior.pt")]
    if name == "posenet":
        extra += ["--routenet", str(trained / "routenet.pt")]
    assert _train(name, tiny_dataset, out, _config(tmp_path, name, epochs=1), *extra) == 0
    net = CLASSES[name].from_checkpoint(out / f"{name}.pt")
    assert sum(p.numel() for p in net.parameters()) > 0
    assert (out / f"{name}.last.pt").is_file() and (out / f"{name}_losses.png").is_file()


def test_the_same_seed_gives_the_same_weights(trained, tiny_dataset, tmp_path):
    cfg = _config(tmp_path, "routenet", epochs=1)
    extra = ["--prior", str(trained / "prior.pt")]
    for out in ("a", "b"):
        assert _train("routenet", tiny_dataset, tmp_path / out, cfg, *extra) == 0
    a, b = (read_checkpoint(tmp_path / out / "routenet.pt")["state_dict"] for out in ("a", "b"))
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_resume_continues_to_the_uninterrupted_weights(trained, tiny_dataset, tmp_path):
    extra = ["--prior", str(trained / "prior.pt")]
    assert _train("goalnet", tiny_dataset, tmp_path / "full", _config(tmp_path, "goalnet", 2), *extra) == 0
    assert _train("goalnet", tiny_dataset, tmp_path / "part", _config(tmp_path, "goalnet", 1), *extra) == 0
    assert _train("goalnet", tiny_dataset, tmp_path / "part", _config(tmp_path, "goalnet", 2), *extra,
                  "--resume") == 0
    rows = list(csv.DictReader(open(tmp_path / "part" / "goalnet_losses.csv")))
    assert len(rows) == 2
    a, b = (read_checkpoint(tmp_path / d / "goalnet.pt")["state_dict"] for d in ("full", "part"))
    assert all(torch.equal(a[k], b[k]) for k in a)
    # without --resume a finished run is never overwritten
    assert _train("goalnet", tiny_dataset, tmp_path / "part", _config(tmp_path, "goalnet", 2), *extra) == 2


def test_a_missing_prior_is_a_clear_error(tiny_dataset, tmp_path, caplog):
    cfg = _config(tmp_path, "routenet", 1)
    assert _train("routenet", tiny_dataset, tmp_path / "ck", cfg) == 2
    assert "pose prior" in caplog.text and "train prior" in caplog.text
    caplog.clear()
    assert _train("routenet", tiny_dataset, tmp_path / "ck", cfg, "--prior", str(tmp_path / "nope.pt")) == 2
    assert "nope.pt" in caplog.text and "does not exist" in caplog.text


def test_posenet_without_a_trained_routenet_is_a_clear_error(trained, tiny_dataset, tmp_path, caplog):
    assert _train("posenet", tiny_dataset, tmp_path / "ck", _config(tmp_path, "posenet", 1),
                  "--prior", str(trained / "prior.pt")) == 2
    assert "RouteNet" in caplog.text and "routenet.pt" in caplog.text


def test_all_on_a_dataset_with_latents_needs_the_prior_that_wrote_them(trained, tmp_path, caplog):
    ds = tmp_path / "latent_ds"
    cfg = DatasetConfig(motion_seconds=3.0, test_fraction=0.5, stride=20, prior_checkpoint=str(trained / "prior.pt"))
    generate_dataset(ds, num_scenes=2, motions_per_scene=1, seed=4, workers=1, source="synthetic", cfg=cfg,
                     progress=False)
    assert _train("all", ds, tmp_path / "ck", _config(tmp_path)) == 2
    assert "latents" in caplog.text and "prior.pt" in caplog.text and not (tmp_path / "ck" / "prior.pt").exists()
    # with the stored latents GoalNet needs no prior at all
    assert _train("goalnet", ds, tmp_path / "ck2", _config(tmp_path, "goalnet", 1)) == 0


def test_all_under_torchrun_with_two_gloo_processes(tiny_dataset, tmp_path):
    cfg = _config(tmp_path)
    cfg.write_text(cfg.read_text().replace("train:\n", "train:\n  device: cpu\n", 1))
    out = tmp_path / "ck"
    p = train_two_processes("all", "--dataset", str(tiny_dataset), "--out", str(out), "--config", str(cfg), "--quiet")
    assert p.returncode == 0, p.stdout + p.stderr
    for name, cls in CLASSES.items():
        losses = json.loads((out / f"{name}_losses.json").read_text())
        digests = losses["replica_digests"]
        assert losses["world_size"] == 2 and len(digests) == 2 and digests[0] == digests[1]
        cls.from_checkpoint(out / f"{name}.pt")


def test_a_missing_dataset_is_a_clear_error(tmp_path, caplog):
    for cmd in ("goalnet", "all"):
        assert _train(cmd, tmp_path / "nothing", tmp_path / "ck", _config(tmp_path, "goalnet", 1)) == 2
    assert "no dataset there" in caplog.text


def test_the_shipped_settings_keep_the_paper_values_but_posenets_lr():
    cfg = TrainConfig.from_config()
    assert (cfg.goalnet.lr, cfg.routenet.lr, cfg.posenet.lr) == (1e-3, 1e-3, 1e-3)   # paper PoseNet: 3e-6
    # the prior trains longer and with a lighter KL term than VPoser v2's defaults (README "Training")
    assert (cfg.prior.epochs, cfg.prior.kl_weight) == (100, 5e-4)
    assert cfg == dataclasses.replace(TrainConfig(), prior=dataclasses.replace(TrainConfig().prior, epochs=100,
                                                                               kl_weight=5e-4))
    assert not (cfg.goalnet.store_fp16 or cfg.routenet.store_fp16 or cfg.posenet.store_fp16)


def test_an_ablation_variant_trains_with_its_scene_feature_and_losses(trained, tiny_dataset, tmp_path):
    out = tmp_path / "backbone"
    assert _train("all", tiny_dataset, out, _config(tmp_path, epochs=1), "--prior", str(trained / "prior.pt"),
                  "--variant", "backbone") == 0
    for name in CLASSES:
        ck = read_checkpoint(out / f"{name}.pt")
        assert ck["meta"]["variant"] == "backbone"
        scene = ck["config"].scene
        assert (scene.use_points, scene.use_sap, scene.use_bep) == (True, False, False)
        assert ck["config"].loss.lambdas[5:] == (0.0, 0.0)
    rows = list(csv.DictReader(open(out / "posenet_losses.csv")))
    assert float(rows[-1]["state"]) > 0            # logged, but weighs nothing in L_pose


def test_ship_writes_a_float16_set_with_checksums_that_loads(trained, tmp_path, capsys):
    from demos_ros.core.nets import bundle
    dst = tmp_path / "weights"
    assert cli.main(["ship", "--from", str(trained), "--to", str(dst)]) == 0
    assert "SHA256SUMS" in capsys.readouterr().out
    assert sorted(bundle.verify_manifest(dst)) == sorted(bundle.NETWORK_FILES)
    record = json.loads((dst / "training.json").read_text())
    assert set(record["networks"]) == set(CLASSES) and record["networks"]["posenet"]["epochs"] == 2
    assert record["networks"]["routenet"]["last"]["val_loss"] > 0 and record["prior"]["eval"]["mpjpe_mm_mean"] > 0
    nets = bundle.load_networks(dst)
    src = bundle.load_networks(trained)
    for a, b in ((nets.route, src.route), (nets.pose, src.pose), (nets.prior, src.prior)):
        for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items()):
            assert ka == kb and torch.allclose(va.float(), vb.float(), atol=1e-2, rtol=1e-2)
    assert torch.load(dst / "prior.pt", weights_only=True)["encoder_net.2.weight"].dtype == torch.float16
    # with --data the set names the data in words, not the training machine's paths
    labelled = tmp_path / "labelled"
    assert cli.main(["ship", "--from", str(trained), "--to", str(labelled), "--data", "two synthetic scenes"]) == 0
    text = (labelled / "training.json").read_text() + str(read_checkpoint(labelled / "posenet.pt")["meta"])
    assert "two synthetic scenes" in text and str(trained.parent) not in text
    # shipping into the training directory itself is refused
    assert cli.main(["ship", "--from", str(trained), "--to", str(trained)]) == 2
