"""Command line of training: one subcommand per network, from the config files.

    python -m demos_ros.core.train prior --dataset DIR --out CKPT_DIR [--config A.yaml ...] [--resume]
    python -m demos_ros.core.train goalnet|routenet --dataset DIR --out CKPT_DIR [--prior CKPT] [--resume]
    python -m demos_ros.core.train posenet --dataset DIR --out CKPT_DIR [--prior CKPT] [--routenet CKPT]
    python -m demos_ros.core.train all --dataset DIR --out CKPT_DIR [--prior CKPT]   # prior, GoalNet, RouteNet, PoseNet
    python -m demos_ros.core.train all --dataset DIR --out CKPT_DIR --prior CKPT --variant backbone|abs|sap|bep
    python -m demos_ros.core.train ship --from CKPT_DIR --to demos_ros/weights [--data TEXT]   # float16 + SHA256SUMS
    torchrun --standalone --nproc-per-node 2 -m demos_ros.core.train prior --dataset DIR --out CKPT_DIR

Settings come from section ``train`` of the config files (``--config``,
default every shipped ``config/*.yaml``; :class:`~demos_ros.core.train.config.TrainConfig`);
``--epochs`` replaces the network's epoch count; ``--variant`` trains one of
the paper's ablation rows (:mod:`demos_ros.core.train.ablation`).  A subcommand registers
itself in :func:`build_parser` with its own ``add_*`` function and a ``run``
function ``(args, TrainConfig, Processes) -> int``; the process group, torch
threads, config errors and missing datasets are handled here once for all.
The networks (:mod:`demos_ros.core.train.networks`) read the pose prior from
``--prior`` (default ``CKPT_DIR/prior.pt`` when it exists); ``posenet`` reads the
trained RouteNet from ``--routenet`` (default ``CKPT_DIR/routenet.pt``); ``all``
trains the prior first unless ``--prior`` names one, then the three networks
into one directory (a dataset that stores θp latents needs ``--prior``: the
prior that wrote them).
Exit status 2: a bad configuration, a missing dataset, prior or RouteNet, or a
refused resume (the message says which).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from pathlib import Path

import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.prior import PriorCheckpointError
from demos_ros.core.config import ConfigError
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.nets import bundle
from demos_ros.core.nets.checkpoint import CheckpointError
from demos_ros.core.nets.config import NetsConfig
from demos_ros.core.nets.inputs import InputError
from demos_ros.core.nets.routenet import RouteNet
from demos_ros.core.perception import PerceptionConfig
from demos_ros.core.train import distributed, networks, prior, ship
from demos_ros.core.train.ablation import VARIANTS, ablation_config
from demos_ros.core.train.config import TrainConfig
from demos_ros.core.train.distributed import Processes
from demos_ros.core.train.loop import TrainError, state_file

log = logging.getLogger("demos_ros.train")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, required=True, help="dataset directory (python -m demos_ros.core.dataset)")
    p.add_argument("--out", type=Path, required=True, help="checkpoint directory (created)")
    p.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")
    p.add_argument("--epochs", type=int, default=None, help="replace the configured number of epochs")
    p.add_argument("--resume", action="store_true", help="continue the run saved in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _variant(p: argparse.ArgumentParser) -> None:
    p.add_argument("--variant", choices=sorted(VARIANTS), default=None,
                   help="an ablation row of the paper instead of the configured networks: "
                        + ", ".join(f"{k} ({v[0]})" for k, v in VARIANTS.items()))


def _with_epochs(section, epochs):
    if epochs is None:
        return section
    try:
        return dataclasses.replace(section, epochs=epochs)
    except ValueError as exc:
        raise ConfigError(f"--epochs: {exc}") from exc


# -- prior -------------------------------------------------------------------
def _run_prior(a: argparse.Namespace, cfg: TrainConfig, procs: Processes) -> int:
    pcfg = _with_epochs(cfg.prior, a.epochs)
    reader = DatasetReader(a.dataset)
    train_poses = prior.dataset_poses(reader, "train")
    test_poses = prior.dataset_poses(reader, "test")
    if procs.is_main:
        log.info("prior: %d training poses, %d test poses from %s, %d process(es) on %s",
                 len(train_poses), len(test_poses), a.dataset, procs.world_size, procs.device)
    t0 = time.perf_counter()
    result = prior.train_prior_on(train_poses, test_poses, pcfg, a.out, procs, resume=a.resume,
                                  progress=not a.quiet)
    seconds = time.perf_counter() - t0
    if not procs.is_main:
        return 0
    errors = prior.prior_errors(result.model, test_poses if len(test_poses) else train_poses,
                                BodyModel.from_config(a.config))
    path = prior.write_eval(a.out, errors, {
        "split": "test" if len(test_poses) else "train", "dataset": str(a.dataset),
        "train_poses": len(train_poses), "epochs": pcfg.epochs, "world_size": procs.world_size,
        "train_seconds": seconds, "final_loss": result.history[-1]["loss"] if result.history else None})
    print(f"prior: {errors['frames']} {'test' if len(test_poses) else 'train'} poses, joint angle error "
          f"{errors['joint_angle_deg_mean']:.2f} deg, MPJPE {errors.get('mpjpe_mm_mean', float('nan')):.1f} mm; "
          f"trained in {seconds:.1f} s")
    print(f"wrote {Path(a.out) / prior.WEIGHTS_FILE}, {path.name} and prior_losses.csv/json/png")
    return 0


# -- goalnet, routenet, posenet, all ----------------------------------------
def _prior_path(a: argparse.Namespace) -> Path | None:
    """--prior, else OUT/prior.pt when it exists."""
    if a.prior is not None:
        return a.prior
    default = Path(a.out) / prior.WEIGHTS_FILE
    return default if default.exists() else None


def _train_net(name: str, a: argparse.Namespace, cfg: TrainConfig, procs: Processes, prior_path: Path | None,
               resume: bool) -> int:
    settings = _with_epochs(getattr(cfg, name), a.epochs)
    nets_cfg = NetsConfig.from_config(a.config)
    variant = getattr(a, "variant", None)
    if variant is not None:
        nets_cfg = ablation_config(nets_cfg, variant)
    data = networks.open_data(a.dataset, nets_cfg.scene, PerceptionConfig.from_config(a.config))
    pose_prior = None
    if prior_path is not None:
        pose_prior = networks.load_prior(prior_path)
    elif name == "posenet" or not data.has_latent:
        raise TrainError(f"{name}: no pose prior: {Path(a.out) / prior.WEIGHTS_FILE} does not exist and no --prior "
                         "was given; train one with `python -m demos_ros.core.train prior --dataset DIR --out "
                         "DIR` (or use `all`)")
    route_net = body_model = None
    if name == "posenet":
        route_path = getattr(a, "routenet", None) or networks.weights_file(a.out, "routenet")
        if not Path(route_path).exists():
            raise TrainError(f"posenet: no trained RouteNet at {route_path}; train it first with `python -m "
                             "demos_ros.core.train routenet ...` or pass --routenet CKPT")
        route_net = RouteNet.from_checkpoint(route_path)
        body_model = BodyModel.from_config(a.config)
    if procs.is_main:
        log.info("%s: %d training and %d validation samples from %s (maps %s, latents %s), %d process(es) on %s",
                 name, len(data.train), len(data.test) if data.test else 0, a.dataset, data.perception,
                 "stored" if data.has_latent else "from the prior", procs.world_size, procs.device)
    t0 = time.perf_counter()
    result = networks.train_network(name, data, nets_cfg, settings, a.out, procs, prior=pose_prior,
                                    route_net=route_net, body_model=body_model, resume=resume,
                                    progress=not a.quiet, meta={"prior": str(prior_path), "variant": variant})
    seconds = time.perf_counter() - t0
    networks.barrier(procs)                # NAME.pt is on disk for every rank
    if procs.is_main and result.history:
        last = result.history[-1]
        per_k = sum(r["seconds"] for r in result.history) / len(result.history) / len(data.train) * 1000.0
        val = f", validation loss {last['val_loss']:.4g}" if "val_loss" in last else ""
        print(f"{name}: {settings.epochs} epochs in {seconds:.1f} s ({per_k:.1f} s per epoch per 1000 samples), "
              f"final loss {last['loss']:.4g}{val}")
        print(f"wrote {networks.weights_file(a.out, name)} and {name}_losses.csv/json/png")
    return 0


def _run_net(a: argparse.Namespace, cfg: TrainConfig, procs: Processes) -> int:
    return _train_net(a.command, a, cfg, procs, _prior_path(a), a.resume)


def _run_all(a: argparse.Namespace, cfg: TrainConfig, procs: Processes) -> int:
    """The prior (unless --prior names one), then GoalNet, RouteNet and PoseNet into --out.

    With --resume every stage that left a state file continues and the others start."""
    prior_path = a.prior
    if prior_path is None and DatasetReader(a.dataset).has_latent:
        manifest = json.loads((Path(a.dataset) / "manifest.json").read_text()) \
            if (Path(a.dataset) / "manifest.json").is_file() else {}
        written = manifest.get("config", {}).get("dataset", {}).get("prior_checkpoint") or "(not recorded)"
        raise TrainError(f"{a.dataset} stores θp latents written by the prior {written}; a newly trained prior "
                         "would not match them: pass that prior with --prior")
    if prior_path is None:
        rc = _run_prior(argparse.Namespace(**{**vars(a), "resume": a.resume and state_file(a.out, prior.NAME)
                                              .exists()}), cfg, procs)
        networks.barrier(procs)
        if rc:
            return rc
        prior_path = Path(a.out) / prior.WEIGHTS_FILE
    for name in networks.NAMES:
        rc = _train_net(name, a, cfg, procs, prior_path, a.resume and state_file(a.out, name).exists())
        if rc:
            return rc
    return 0


# -- ship ------------------------------------------------------------------------
def _run_ship(a: argparse.Namespace) -> int:
    try:
        nets = ship.ship(a.source, a.to, a.data)
    except CheckpointError as exc:
        log.error("%s", exc)
        return 2
    total = sum((nets.directory / f).stat().st_size for f in bundle.NETWORK_FILES)
    print(f"shipped {a.source} -> {nets.directory}: {', '.join(bundle.NETWORK_FILES)} ({total / 1e6:.1f} MB, "
          f"float16), {bundle.MANIFEST_FILE}, {ship.RECORD_FILE}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m demos_ros.core.train", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("prior", help="train the VPoser-architecture pose prior on a dataset's poses")
    _common(p)
    p.set_defaults(func=_run_prior)
    helps = {"goalnet": "train GoalNet (CVAE over the goal, L_goal)",
             "routenet": "train RouteNet (the route R_{1:k}, L_route)",
             "posenet": "train PoseNet (CVAE over P_{1:k}, L_pose) on the recorded route and a frozen RouteNet"}
    for name in networks.NAMES:
        p = sub.add_parser(name, help=helps[name])
        _common(p)
        p.add_argument("--prior", type=Path, default=None, help="pose prior checkpoint (default: OUT/prior.pt)")
        _variant(p)
        if name == "posenet":
            p.add_argument("--routenet", type=Path, default=None,
                           help="trained RouteNet whose encoder PoseNet reads (default: OUT/routenet.pt)")
        p.set_defaults(func=_run_net)
    p = sub.add_parser("all", help="the prior (unless --prior is given), then GoalNet, RouteNet, PoseNet")
    _common(p)
    p.add_argument("--prior", type=Path, default=None, help="use this pose prior instead of training one")
    _variant(p)
    p.set_defaults(func=_run_all)
    p = sub.add_parser("ship", help="write a trained set as float16 weights with SHA256SUMS and training.json")
    p.add_argument("--from", dest="source", type=Path, required=True, help="training directory (train all --out)")
    p.add_argument("--to", type=Path, required=True, help="directory to write (e.g. demos_ros/weights)")
    p.add_argument("--data", default=None, help="the training data in words (replaces the recorded local paths)")
    p.set_defaults(func=_run_ship, standalone=True)
    return ap


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
    if getattr(a, "standalone", False):
        return a.func(a)
    try:
        cfg = TrainConfig.from_config(a.config)
        if not (a.dataset / "index.json").is_file():
            raise DatasetFormatError(f"--dataset {a.dataset}: no dataset there (no index.json); make one with "
                                     "`python -m demos_ros.core.dataset generate --out DIR ...`")
        torch.set_num_threads(cfg.num_threads)
        procs = distributed.start(cfg.device)
    except (ConfigError, DatasetFormatError, RuntimeError) as exc:
        log.error("%s", exc)
        return 2
    try:
        return a.func(a, cfg, procs)
    except (ConfigError, DatasetFormatError, TrainError, CheckpointError, PriorCheckpointError, InputError) as exc:
        log.error("%s", exc)
        return 2
    finally:
        distributed.stop(procs)


if __name__ == "__main__":
    sys.exit(main())
