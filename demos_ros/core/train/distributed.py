"""Processes of one training run: plain (one process) or ``torchrun`` (DistributedDataParallel).

``torchrun --standalone --nproc-per-node P -m demos_ros.core.train …`` starts P
processes with ``RANK``, ``WORLD_SIZE`` and ``LOCAL_RANK`` set;
:func:`start` joins them into one process group (gloo on CPU, NCCL on GPUs)
and :func:`stop` leaves it.  Without those variables the run is one process
and nothing is initialised.  All processes must see the same output directory
(one machine, or a shared file system): rank 0 writes, every rank reads the
checkpoint it resumes from.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Processes:
    """Where this process stands in the run."""

    rank: int = 0                    # 0 .. world_size - 1; rank 0 writes files and shows progress
    world_size: int = 1              # number of training processes
    device: torch.device = torch.device("cpu")   # where this process's model and batches live

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def pick_device(device: str, local_rank: int = 0) -> torch.device:
    """``auto``/``cpu``/``cuda`` -> the device of a process (one GPU per local rank)."""
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda":
        if not torch.cuda.is_available():
            raise RuntimeError("train.device is cuda but torch sees no GPU; use device: auto or cpu")
        return torch.device("cuda", local_rank % torch.cuda.device_count())
    return torch.device("cpu")


def start(device: str = "auto") -> Processes:
    """Join the process group ``torchrun`` set up (if any) and return this process's place."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    dev = pick_device(device, local_rank)
    if world_size <= 1:
        return Processes(0, 1, dev)
    if not dist.is_initialized():
        if dev.type == "cuda":
            torch.cuda.set_device(dev)
        dist.init_process_group(backend="nccl" if dev.type == "cuda" else "gloo")
    return Processes(dist.get_rank(), dist.get_world_size(), dev)


def stop(procs: Processes) -> None:
    """Leave the process group :func:`start` joined, all ranks together: a rank that destroyed
    its group and exited while another was still working (rank 0 evaluating the prior after
    training) was aborted by gloo ("terminate called without an active exception")."""
    if procs.distributed and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()

