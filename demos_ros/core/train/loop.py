"""The training loop every network shares: seeds, progress, checkpoints, resume, loss curves, DDP.

    procs = distributed.start(cfg.device)
    result = fit("goalnet", model, train_set, loss_fn, optimizer, cfg.goalnet, out_dir, procs,
                 val_set=test_set, resume=False)

``loss_fn(model, batch) -> (total, {term: float})`` is the only thing a network
adds (``batch`` is what the DataLoader collates from ``train_set``, already on
the process's device); ``model`` is the network, wrapped in
DistributedDataParallel when the run has several processes.  ``settings`` is
any config with ``epochs``, ``batch_size``, ``seed`` and ``checkpoint_every``
(:class:`~demos_ros.core.train.config.NetTrainConfig`, ``PriorTrainConfig``).

Files written by rank 0 into ``out_dir`` (``NAME`` = the network's name):

=====================  =========================================================
NAME.last.pt           resumable state: ``state_dict`` (the network's own
                       parameter names), ``optimizer``, ``epoch`` (last finished,
                       0-based), ``history``, ``meta``; written every
                       ``checkpoint_every`` epochs and after the last one;
                       ``torch.load(weights_only=True)`` reads it
NAME_losses.csv        one row per epoch: epoch, mean training loss and terms,
                       ``val_*`` (when a validation set is given), seconds
NAME_losses.json       the same rows plus name, world size and the replica digests
NAME_losses.png        the curves (matplotlib Agg), one panel per loss term
=====================  =========================================================

Reproducibility: the model's initial weights are the caller's (seed before
building it); shuffling is a :class:`DistributedSampler` seeded with ``seed``
and reshuffled by epoch; torch's global generator (dropout, sampling noise) is
re-seeded at the start of every epoch from (seed, epoch, rank).  A run resumed
from a checkpoint therefore continues exactly as the uninterrupted run would.

Several processes (``torchrun``): each takes every ``world_size``-th sample,
gradients are averaged by DistributedDataParallel, the per-epoch losses are
summed over processes, buffers (BatchNorm statistics) are copied from rank 0
at the end of every epoch, and at the end every rank's weights are hashed and
compared -- a mismatch raises :class:`TrainError`.
"""
from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import time
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple, Optional, Protocol

import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset, DistributedSampler
from tqdm import tqdm

from demos_ros.core.train.distributed import Processes

log = logging.getLogger(__name__)

LossFn = Callable[[nn.Module, Any], "tuple[torch.Tensor, dict[str, float]]"]


class TrainError(RuntimeError):
    """A training run cannot start or continue; the message says what to do."""


class LoopSettings(Protocol):
    """The config fields :func:`fit` reads."""

    epochs: int
    batch_size: int
    seed: int
    checkpoint_every: int


class FitResult(NamedTuple):
    model: nn.Module                       # the trained network (eval mode), not the DDP wrapper
    history: list[dict[str, float]]        # one row per epoch (see the module docstring)
    replica_digests: list[str]             # sha256 of every rank's weights (one entry per process)


def state_file(out_dir: os.PathLike | str, name: str) -> Path:
    return Path(out_dir) / f"{name}.last.pt"


def epoch_seed(seed: int, epoch: int, rank: int) -> int:
    """Seed of torch's global generator for one epoch of one process."""
    return (seed * 1_000_003 + epoch * 7_919 + rank * 104_729) % (2 ** 63)


def to_device(batch: Any, device: torch.device) -> Any:
    """Move the tensors of a collated batch (tensor, dict, list or tuple) to ``device``."""
    if isinstance(batch, torch.Tensor):
        return batch.to(device, non_blocking=True)
    if isinstance(batch, Mapping):
        return {k: to_device(v, device) for k, v in batch.items()}
    if isinstance(batch, (list, tuple)):
        return type(batch)(to_device(v, device) for v in batch)
    return batch


def weights_digest(model: nn.Module) -> str:
    """sha256 of every parameter and buffer (name, dtype, bytes) of ``model``."""
    h = hashlib.sha256()
    for k, v in sorted(model.state_dict().items()):
        h.update(k.encode())
        h.update(str(v.dtype).encode())
        h.update(v.detach().cpu().contiguous().view(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def _plain(x: Any) -> Any:
    """A config as JSON-able data (dataclasses, tuples, paths)."""
    if is_dataclass(x):
        return _plain(asdict(x))
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return str(x)


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"settings": {"lr": 1}} -> {"settings.lr": 1}."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _atomic_save(obj: Any, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def write_history(out_dir: os.PathLike | str, name: str, history: list[dict[str, float]],
                  extra: Optional[Mapping[str, Any]] = None) -> dict[str, Path]:
    """Write ``NAME_losses.csv``, ``.json`` and ``.png`` (see the module docstring)."""
    out = Path(out_dir)
    files = {"csv": out / f"{name}_losses.csv", "json": out / f"{name}_losses.json",
             "png": out / f"{name}_losses.png"}
    columns = ["epoch"] + sorted({k for row in history for k in row} - {"epoch", "seconds"}) + ["seconds"]
    with open(files["csv"], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for row in history:
            w.writerow({k: row.get(k, "") for k in columns})
    files["json"].write_text(json.dumps({"name": name, **_plain(extra or {}), "history": history}, indent=1))
    _plot(files["png"], name, history)
    return files


def _plot(path: Path, name: str, history: list[dict[str, float]]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    terms = sorted({k for row in history for k in row if k not in ("epoch", "seconds") and not k.startswith("val_")})
    terms = ["loss"] + [t for t in terms if t != "loss"] if "loss" in terms else terms
    fig, axes = plt.subplots(1, len(terms), figsize=(3.2 * len(terms), 2.8), squeeze=False)
    epochs = [row["epoch"] + 1 for row in history]
    for ax, term in zip(axes[0], terms):
        ax.plot(epochs, [row.get(term, math.nan) for row in history], "o-", ms=3, label="train")
        if any(f"val_{term}" in row for row in history):
            ax.plot(epochs, [row.get(f"val_{term}", math.nan) for row in history], "s--", ms=3, label="validation")
        ax.set_title(term)
        ax.set_xlabel("epoch")
        values = [row.get(term, math.nan) for row in history]
        if all(v > 0 for v in values if math.isfinite(v)) and len(values) > 1:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"{name}: mean losses per epoch", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _reduce(sums: dict[str, float], count: int, procs: Processes, device: torch.device) -> dict[str, float]:
    """Mean of every term over all samples of all processes."""
    keys = sorted(sums)
    v = torch.tensor([sums[k] for k in keys] + [float(count)], dtype=torch.float64, device=device)
    if procs.distributed:
        dist.all_reduce(v)
    n = max(float(v[-1]), 1.0)
    return {k: float(x) / n for k, x in zip(keys, v[:-1])}


def _loader(dataset: Dataset, batch_size: int, procs: Processes, seed: int, shuffle: bool, num_workers: int,
            drop_last: bool):
    sampler = DistributedSampler(dataset, num_replicas=procs.world_size, rank=procs.rank, shuffle=shuffle,
                                 seed=seed, drop_last=drop_last)
    per_process = len(sampler)
    B = min(batch_size, per_process)
    if B < 1 or (drop_last and per_process // B == 0):
        raise TrainError(f"{len(dataset)} samples cannot make one batch for {procs.world_size} process(es)")
    return DataLoader(dataset, batch_size=B, sampler=sampler, drop_last=drop_last, num_workers=num_workers), sampler


def _load_state(file: Path, model: nn.Module, optimizer: torch.optim.Optimizer, meta: Mapping[str, Any],
                device: torch.device):
    try:
        ck = torch.load(file, map_location=device, weights_only=True)
    except Exception as exc:  # noqa: BLE001 - re-raised with the file named
        raise TrainError(f"{file}: cannot be read as a training checkpoint ({exc}); delete it to start over") from exc
    saved, now = _flat(ck.get("meta", {})), _flat(meta)
    diff = sorted(k for k in set(saved) | set(now) if k != "epochs" and saved.get(k) != now.get(k))
    if diff:
        raise TrainError(f"{file} was written with other settings ({', '.join(diff)} differ); resume with the "
                         "same configuration (only epochs and checkpoint_every may change) or choose another --out")
    model.load_state_dict(ck["state_dict"])
    optimizer.load_state_dict(ck["optimizer"])
    return int(ck["epoch"]) + 1, list(ck["history"])


def fit(name: str, model: nn.Module, train_set: Dataset, loss_fn: LossFn, optimizer: torch.optim.Optimizer,
        settings: LoopSettings, out_dir: os.PathLike | str, procs: Processes = Processes(), *,
        val_set: Optional[Dataset] = None, resume: bool = False, progress: bool = True,
        num_workers: int = 0, meta: Optional[Mapping[str, Any]] = None) -> FitResult:
    """Train ``model`` for ``settings.epochs`` epochs (see the module docstring).

    ``resume``: continue from ``NAME.last.pt`` in ``out_dir`` (its settings must
    match ``meta`` except ``epochs`` and ``checkpoint_every``); without it an existing state file is an
    error, so a finished run is never overwritten by accident.  ``meta`` is
    stored with the state (e.g. the whole config section and the dataset path).
    """
    out = Path(out_dir)
    file = state_file(out, name)
    meta = _plain(dict(meta or {}, settings=settings))
    for key in ("epochs", "checkpoint_every"):   # may change when a run is resumed
        meta["settings"].pop(key, None)
    model.to(procs.device)
    start_epoch, history = 0, []
    if file.exists():
        if not resume:
            raise TrainError(f"{file} exists: pass --resume to continue that run, or choose another --out")
        start_epoch, history = _load_state(file, model, optimizer, meta, procs.device)
        log.info("%s: resuming after epoch %d from %s", name, start_epoch, file)
    elif resume:
        raise TrainError(f"--resume: {file} does not exist; nothing to resume (drop --resume to start)")
    if procs.is_main:
        out.mkdir(parents=True, exist_ok=True)
    net = DistributedDataParallel(model) if procs.distributed else model
    loader, sampler = _loader(train_set, settings.batch_size, procs, settings.seed, True, num_workers, True)
    val = _loader(val_set, settings.batch_size, procs, settings.seed, False, num_workers, False)[0] \
        if val_set is not None and len(val_set) > 0 else None
    for epoch in range(start_epoch, settings.epochs):
        t0 = time.perf_counter()
        sampler.set_epoch(epoch)
        torch.manual_seed(epoch_seed(settings.seed, epoch, procs.rank))
        net.train()
        sums: dict[str, float] = {}
        count = 0
        bar = tqdm(loader, desc=f"{name} {epoch + 1}/{settings.epochs}", leave=False,
                   disable=not (progress and procs.is_main), dynamic_ncols=True)
        for batch in bar:
            batch = to_device(batch, procs.device)
            total, terms = loss_fn(net, batch)
            optimizer.zero_grad(set_to_none=True)
            total.backward()
            optimizer.step()
            n = _batch_len(batch)
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v * n
            count += n
            bar.set_postfix(loss=f"{sums['loss'] / count:.4g}" if "loss" in sums else None, refresh=False)
        row = {"epoch": float(epoch), **_reduce(sums, count, procs, procs.device)}
        if val is not None:
            row.update({f"val_{k}": v for k, v in _evaluate(model, val, loss_fn, procs).items()})
        if not math.isfinite(row.get("loss", 0.0)):
            raise TrainError(f"{name}: the loss became {row['loss']} in epoch {epoch + 1}; lower the learning rate")
        if procs.distributed:
            for b in model.buffers():          # BatchNorm statistics: rank 0's
                dist.broadcast(b, 0)
        row["seconds"] = time.perf_counter() - t0
        history.append(row)
        last = epoch + 1 == settings.epochs
        if procs.is_main:
            log.info("%s epoch %d/%d: %s", name, epoch + 1, settings.epochs,
                     ", ".join(f"{k} {v:.4g}" for k, v in row.items() if k != "epoch"))
            if last or (epoch + 1) % settings.checkpoint_every == 0:
                _atomic_save({"state_dict": model.state_dict(), "optimizer": optimizer.state_dict(),
                              "epoch": epoch, "history": history, "meta": {**meta, "epochs": settings.epochs}},
                             file)
                write_history(out, name, history, {"world_size": procs.world_size})
        if procs.distributed:
            dist.barrier()
    model.eval()
    digests = _replica_digests(model, procs)
    if procs.is_main:
        write_history(out, name, history, {"world_size": procs.world_size, "replica_digests": digests})
    return FitResult(model, history, digests)


@torch.no_grad()
def _evaluate(model: nn.Module, loader: DataLoader, loss_fn: LossFn, procs: Processes) -> dict[str, float]:
    """Mean loss terms over a validation set (eval mode, no DDP wrapper, summed over processes)."""
    model.eval()
    sums: dict[str, float] = {}
    count = 0
    for batch in loader:
        batch = to_device(batch, procs.device)
        _, terms = loss_fn(model, batch)
        n = _batch_len(batch)
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + v * n
        count += n
    model.train()
    return _reduce(sums, count, procs, procs.device)


def _replica_digests(model: nn.Module, procs: Processes) -> list[str]:
    digest = weights_digest(model)
    if not procs.distributed:
        return [digest]
    gathered: list[Any] = [None] * procs.world_size
    dist.all_gather_object(gathered, digest)
    if len(set(gathered)) != 1:
        raise TrainError(f"the {procs.world_size} processes ended with different weights {gathered}")
    return list(gathered)


def _batch_len(batch: Any) -> int:
    if isinstance(batch, torch.Tensor):
        return int(batch.shape[0])
    if isinstance(batch, Mapping):
        return _batch_len(next(iter(batch.values())))
    return _batch_len(batch[0])
