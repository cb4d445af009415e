"""Packing a trained set for shipping: float16 weights, their checksums and the training record.

    python -m demos_ros.core.train ship --from /tmp/ckpt --to demos_ros/weights

reads ``goalnet.pt``, ``routenet.pt``, ``posenet.pt`` and ``prior.pt`` of a
training directory (``python -m demos_ros.core.train all`` writes them) and
writes into ``--to``:

* the three networks as :mod:`demos_ros.core.nets.checkpoint` files with
  float16 weights (half the size; widened to float32 on load), their config
  and training meta kept;
* ``prior.pt``, the pose prior's state dict in float16 (VPoser v2 names);
* ``training.json``: per network the epochs, the wall time, the first and
  last training and validation losses (from ``NAME_losses.json``), the
  dataset and sample counts recorded in the checkpoints, and the prior's
  ``prior_eval.json`` when present;
* ``SHA256SUMS`` over the four weight files, which
  :func:`demos_ros.core.nets.bundle.load_networks` checks before loading.

The set is then loaded once to prove it reads back
(:func:`~demos_ros.core.nets.bundle.load_networks`).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Optional

import torch

from demos_ros.core.nets.bundle import (GOAL_FILE, POSE_FILE, PRIOR_FILE, ROUTE_FILE, Networks, load_networks,
                                        load_prior, write_manifest)
from demos_ros.core.nets.checkpoint import CheckpointError, read_checkpoint, save_network
from demos_ros.core.nets.goalnet import GoalNet
from demos_ros.core.nets.posenet import PoseNet
from demos_ros.core.nets.routenet import RouteNet

__all__ = ["RECORD_FILE", "ship"]

RECORD_FILE = "training.json"
_NETS = {"goalnet": (GOAL_FILE, GoalNet), "routenet": (ROUTE_FILE, RouteNet), "posenet": (POSE_FILE, PoseNet)}


def _losses(src: Path, name: str) -> dict[str, Any]:
    """Epochs, wall time and first/last losses of ``NAME_losses.json`` ({} when absent)."""
    f = src / f"{name}_losses.json"
    if not f.is_file():
        return {}
    history = json.loads(f.read_text()).get("history", [])
    if not history:
        return {}
    pick = lambda row: {k: v for k, v in row.items() if k not in ("epoch", "seconds")}  # noqa: E731
    return {"epochs": len(history), "train_seconds": sum(r.get("seconds", 0.0) for r in history),
            "first": pick(history[0]), "last": pick(history[-1])}


def ship(src: os.PathLike | str, dst: os.PathLike | str, data: Optional[str] = None) -> Networks:
    """Write the float16 set of training directory ``src`` into ``dst`` (see the module docstring).

    ``data`` describes the training data in words (e.g. the generate command); it replaces the
    local paths of the dataset, the prior and ``src`` that the checkpoints recorded, so that a
    published set names no machine's directories."""
    src, dst = Path(src), Path(dst)
    if src.resolve() == dst.resolve():
        raise CheckpointError(f"ship: --from and --to are the same directory ({src}); ship into another one")
    dst.mkdir(parents=True, exist_ok=True)
    record: dict[str, Any] = {"source": str(src) if data is None else data, "networks": {}}
    for name, (file, cls) in _NETS.items():
        ck = read_checkpoint(src / file)
        if ck["kind"] != cls.__name__:
            raise CheckpointError(f"{src / file}: holds a {ck['kind']}, not a {cls.__name__}")
        net = cls.from_checkpoint(src / file)
        meta = dict(ck["meta"])
        if data is not None:
            meta.update(dataset=data, prior=f"{PRIOR_FILE} of this set")
        save_network(net, dst / file, ck["config"], half=True, meta=meta)
        record["networks"][name] = {"parameters": sum(p.numel() for p in net.parameters()),
                                    "bytes": (dst / file).stat().st_size,
                                    **{k: meta[k] for k in ("dataset", "train_samples", "perception", "lr", "variant")
                                       if k in meta},
                                    **_losses(src, name)}
    prior = load_prior(src / PRIOR_FILE)
    torch.save({k: (v.half() if v.is_floating_point() else v) for k, v in prior.state_dict().items()}, dst / PRIOR_FILE)
    record["prior"] = {"parameters": sum(p.numel() for p in prior.parameters()),
                       "bytes": (dst / PRIOR_FILE).stat().st_size, **_losses(src, "prior")}
    if (src / "prior_eval.json").is_file():
        record["prior"]["eval"] = json.loads((src / "prior_eval.json").read_text())
        if data is not None:
            record["prior"]["eval"]["dataset"] = data
    (dst / RECORD_FILE).write_text(json.dumps(record, indent=1) + "\n")
    write_manifest(dst)
    return load_networks(dst)
