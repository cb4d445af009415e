"""Settings of the unified sample dataset (section ``dataset`` of ``config/dataset.yaml``).

Defaults are the paper's (section 4.1): a sample is the current body plus the
next k = 60 frames (2 s at 30 FPS), starting frames every 5 frames, and the
train/test split is made by scene, never by motion.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

from demos_ros.core.constants import FPS, HORIZON
from demos_ros.core.config import load_section


@dataclass(frozen=True)
class DatasetConfig:
    """Section ``dataset``: sample windows, split, shards, scene clouds, generation."""

    # --- samples (paper §4.1) ------------------------------------------------
    horizon: int = HORIZON           # k: future frames per sample (2 s at FPS = 30); the networks use HORIZON
    stride: int = 5                  # starting frames are sampled every `stride` frames
    # --- split by scene -------------------------------------------------------
    test_fraction: float = 0.25      # share of scenes held out for test (PROX: 4 of 12, GTA-IM: 3 of 9)
    split_seed: int = 0              # extra seed mixed into the dataset seed for the scene split
    # --- shards -----------------------------------------------------------------
    shard_frames: int = 50000        # a shard is closed once it holds this many frames (~14 MB)
    # --- scene clouds (stored once per scene) ------------------------------------
    cloud_voxel: float = 0.05        # m, voxel down-sampling of the scan before it is stored
    crop_points: int = 20000         # scene points DemosDataset(crop_points=...) returns around the start
                                     # (paper K2 = 20000); entry points pass it (bench/dataset.py)
    # --- generation -------------------------------------------------------------
    scene_kinds: tuple[str, ...] = ("room",)   # kinds drawn in turn: room, hall, street
    motion_seconds: float = 10.0     # length of one synthetic test motion (--motions synthetic)
    motion_program: str = "auto"     # motion generator program: auto (what the scene allows), walk, sit, lie
    precompute_perception: bool = False   # also store SAP/BEP maps per sample (perceive_batch)
    # state balancing (generate --balance-states, demos_ros.core.dataset.balance): programs are
    # picked so these shares of the frames are reached where the scenes allow it
    balance_lying: float = 0.10      # lying frames (program auto gives ~3 %; the training target is >= 8 %)
    balance_sitting: float = 0.15    # sitting frames
    # VPoser checkpoint (file or experiment dir, demos_ros.core.body.prior.VPoser.from_checkpoint);
    # when set, every frame also stores theta_p = the encoder mean of its 21x3 body pose.
    # "" = no prior: only the 21x3 axis-angle pose is stored (index.json has_latent: false).
    prior_checkpoint: str = ""

    def __post_init__(self) -> None:
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1 frame, got {self.horizon}")
        if self.stride < 1:
            raise ValueError(f"stride must be >= 1 frame, got {self.stride}")
        if not 0.0 <= self.test_fraction < 1.0:
            raise ValueError(f"test_fraction must be in [0, 1), got {self.test_fraction}")
        if self.shard_frames < self.horizon + 1:
            raise ValueError(f"shard_frames must hold at least one window ({self.horizon + 1}), "
                             f"got {self.shard_frames}")
        if self.cloud_voxel < 0:
            raise ValueError(f"cloud_voxel must be >= 0 (0 keeps every scan point), got {self.cloud_voxel}")
        if self.crop_points < 1:
            raise ValueError(f"crop_points must be >= 1, got {self.crop_points}")
        bad = [k for k in self.scene_kinds if k not in ("room", "hall", "street")]
        if not self.scene_kinds or bad:
            raise ValueError(f"scene_kinds must be a non-empty list of room/hall/street, got {self.scene_kinds}")
        if self.motion_program not in ("auto", "walk", "sit", "lie"):
            raise ValueError(f"motion_program must be auto, walk, sit or lie, got {self.motion_program!r}")
        if not (0.0 <= self.balance_lying <= 1.0 and 0.0 <= self.balance_sitting <= 1.0):
            raise ValueError(f"balance_lying and balance_sitting must be shares in [0, 1], got "
                             f"{self.balance_lying}, {self.balance_sitting}")
        if not self.motion_seconds * FPS >= self.horizon + 1:
            raise ValueError(f"motion_seconds must give at least horizon + 1 = {self.horizon + 1} frames")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "DatasetConfig":
        """Load section ``dataset`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "dataset", paths, overrides)
