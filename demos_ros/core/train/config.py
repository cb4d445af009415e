"""Settings of ``python -m demos_ros.core.train`` (section ``train`` of ``config/train.yaml``).

One :class:`NetTrainConfig` per network (GoalNet, RouteNet, PoseNet: Adam with
the paper's learning rates {1e-3, 1e-3, 3e-6} and 20 epochs, §4.1; PoseNet ships
with 1e-3 because 3e-6 does not move L_pose on the generated data) and the pose
prior's :class:`~demos_ros.core.body.prior.PriorTrainConfig` (``train.prior``).
Every network section states its learning rate: a partial section in a YAML
file never falls back to another network's value.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Iterable, Literal

from demos_ros.core.body.prior import PriorTrainConfig
from demos_ros.core.config import load_section

OPTIMIZERS = ("adam",)
DEVICES = ("auto", "cpu", "cuda")


@dataclass(frozen=True)
class NetTrainConfig:
    """What the shared loop needs to train one network (``train.goalnet`` etc.)."""

    lr: float                        # Adam step size (paper §4.1: 1e-3 GoalNet, 1e-3 RouteNet, 3e-6 PoseNet;
                                     # shipped PoseNet: 1e-3, 3e-6 leaves L_pose flat on the generated data)
    optimizer: Literal["adam"] = "adam"   # the paper trains every network with Adam (§4.1)
    weight_decay: float = 0.0        # L2 on the weights (paper: none stated)
    epochs: int = 20                 # passes over the training samples (paper §4.1: 20)
    batch_size: int = 32             # samples per step and process (paper: not stated)
    seed: int = 0                    # init, shuffling and sampling noise; the same seed gives the same run
    checkpoint_every: int = 1        # epochs between resumable checkpoints (the last epoch always writes one)
    num_workers: int = 0             # DataLoader worker processes per training process
    store_fp16: bool = False         # NAME.pt holds float16 weights (half the size; widened to float32 on load)

    def __post_init__(self) -> None:
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {list(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.weight_decay < 0:
            raise ValueError(f"weight_decay must be >= 0, got {self.weight_decay}")
        for name in ("epochs", "batch_size", "checkpoint_every"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.num_workers < 0:
            raise ValueError(f"num_workers must be >= 0, got {self.num_workers}")


@dataclass(frozen=True)
class TrainConfig:
    """Section ``train``: one entry per network plus the pose prior."""

    num_threads: int = 1             # torch threads per process (1: the cores are shared with perception)
    device: str = "auto"             # auto (cuda when present, else cpu), cpu or cuda
    goalnet: NetTrainConfig = field(default_factory=lambda: NetTrainConfig(lr=1e-3))    # paper: 1e-3
    routenet: NetTrainConfig = field(default_factory=lambda: NetTrainConfig(lr=1e-3))   # paper: 1e-3
    posenet: NetTrainConfig = field(default_factory=lambda: NetTrainConfig(lr=1e-3))    # paper: 3e-6 (flat here)
    prior: PriorTrainConfig = field(default_factory=PriorTrainConfig)  # VPoser-architecture pose prior

    def __post_init__(self) -> None:
        if self.num_threads <= 0:
            raise ValueError(f"num_threads must be positive, got {self.num_threads}")
        if self.device not in DEVICES:
            raise ValueError(f"device must be one of {list(DEVICES)}, got {self.device!r}")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "TrainConfig":
        """Load section ``train`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "train", paths, overrides)
