"""Command line of training: one subcommand per network, from the config files.

    python -m demos_ros.core.train prior --dataset DIR --out CKPT_DIR [--config A.yaml ...] [--resume]
    torchrun --standalone --nproc-per-node 2 -m demos_ros.core.train prior --dataset DIR --out CKPT_DIR

Settings come from section ``train`` of the config files (``--config``,
default every shipped ``config/*.yaml``; :class:`~demos_ros.core.train.config.TrainConfig`);
``--epochs`` replaces the network's epoch count.  A subcommand registers
itself in :func:`build_parser` with its own ``add_*`` function and a ``run``
function ``(args, TrainConfig, Processes) -> int``; the process group, torch
threads, config errors and missing datasets are handled here once for all.
Exit status 2: a bad configuration, a missing dataset or a refused resume
(the message says which).
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
import time
from pathlib import Path

import torch

from demos_ros.core.body.model import BodyModel
from demos_ros.core.config import ConfigError
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.train import distributed, prior
from demos_ros.core.train.config import TrainConfig
from demos_ros.core.train.distributed import Processes
from demos_ros.core.train.loop import TrainError

log = logging.getLogger("demos_ros.train")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, required=True, help="dataset directory (python -m demos_ros.core.dataset)")
    p.add_argument("--out", type=Path, required=True, help="checkpoint directory (created)")
    p.add_argument("--config", type=Path, nargs="*", default=None, help="YAML files (default: config/*.yaml)")
    p.add_argument("--epochs", type=int, default=None, help="replace the configured number of epochs")
    p.add_argument("--resume", action="store_true", help="continue the run saved in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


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


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m demos_ros.core.train", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("prior", help="train the VPoser-architecture pose prior on a dataset's poses")
    _common(p)
    p.set_defaults(func=_run_prior)
    return ap


def main(argv=None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    a = build_parser().parse_args(argv)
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
    except (ConfigError, DatasetFormatError, TrainError) as exc:
        log.error("%s", exc)
        return 2
    finally:
        distributed.stop(procs)


if __name__ == "__main__":
    sys.exit(main())
