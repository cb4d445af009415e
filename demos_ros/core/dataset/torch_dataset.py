"""PyTorch ``Dataset`` over a dataset directory (lazy, memory-mapped, DataLoader-safe).

    cfg = DatasetConfig.from_config()            # at the entry point (crop_points: 20000, paper K2)
    ds = DemosDataset("/data/demos", split="train", crop_points=cfg.crop_points)
    loader = torch.utils.data.DataLoader(ds, batch_size=32, num_workers=2, shuffle=True)
    batch = next(iter(loader))     # dict of tensors, a leading B on every entry

Every item is the sample of :meth:`DatasetReader.sample` (see
``demos_ros.core.dataset.reader`` for keys, shapes and units: K = 60 future
frames) as torch tensors (float32, int64 for integers, bool for masks), plus,
with ``crop_points = P > 0``, the scene cloud around the start for perception:

=============  ===========  =======  ===================================================
cloud          (P, 3)       float32  the P stored scene points nearest to the current
                                     pelvis t0, nearest first, world frame, m; rows past
                                     the scene's point count are zero
cloud_mask     (P,)         bool     True for real points
=============  ===========  =======  ===================================================

With ``perception="compute"`` the SAP/BEP maps (``sap``, ``sap_mask`` (L1, L2),
``bep``, ``bep_mask`` (M, M)) are computed on the fly from the stored cloud at
t0 and the current body heading (:func:`demos_ros.core.rotations.body_heading`,
defined while lying too) with :func:`demos_ros.core.perception.perceive` and
``perception_cfg`` (the caller's typed config; the dataclass defaults when
omitted); ``"stored"`` returns the maps precomputed at generation time.

Nothing is opened in ``__init__`` beyond ``index.json``: shards and clouds are
memory-mapped by whichever process reads them first, so the same object works
with ``num_workers = 0`` and with worker processes.
"""
from __future__ import annotations

import dataclasses
from collections import OrderedDict
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch.utils.data import Dataset

from demos_ros.core import rotations
from demos_ros.core.dataset.format import DatasetFormatError
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive


def nearest_points(cloud, root: np.ndarray, P: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``P`` points of a :class:`SceneCloud` nearest to ``root`` (3,), nearest first,
    zero-padded: (points (P, 3) float32, mask (P,) bool)."""
    nb = cloud.knn(root, P)
    order = np.argsort(nb.d2)                                          # nearest first
    n = len(order)
    pts = np.zeros((P, 3), np.float32)
    pts[:n, 0], pts[:n, 1], pts[:n, 2] = nb.x[order], nb.y[order], nb.z[order]
    mask = np.zeros(P, bool)
    mask[:n] = True
    return pts, mask


class DemosDataset(Dataset):
    """Samples of one split as dicts of tensors (see the module docstring)."""

    def __init__(self, root: str | Path, split: str = "train", crop_points: int = 0,
                 perception: Literal["none", "stored", "compute"] = "none",
                 perception_cfg: PerceptionConfig = PerceptionConfig(), cloud_cache: int = 16) -> None:
        self.reader = DatasetReader(root)
        self.split = split
        self.rows = self.reader.split_index(split)                    # (S, 2) shard, row
        if crop_points < 0:
            raise ValueError(f"crop_points must be >= 0, got {crop_points}")
        self.crop_points = int(crop_points)
        if perception not in ("none", "stored", "compute"):
            raise ValueError(f"perception must be 'none', 'stored' or 'compute', got {perception!r}")
        if perception == "stored" and not self.reader.has_perception:
            raise DatasetFormatError(f"{root} stores no SAP/BEP maps; regenerate with precompute_perception "
                                     "or use perception='compute'")
        self.perception = perception
        self.perception_cfg = perception_cfg
        self.cloud_cache = int(cloud_cache)
        self._clouds: OrderedDict[int, object] = OrderedDict()

    def __len__(self) -> int:
        return len(self.rows)

    def _scene_cloud(self, scene: int, kind: str):
        """SceneCloud of a scene's stored points, built once per process (LRU-cached).

        ``kind`` "crop": no second voxel pass (the stored cloud is down-sampled
        already); "perception": the perception configuration as it is.
        """
        key = (scene, kind)
        cloud = self._clouds.get(key)
        if cloud is None:
            cfg = self.perception_cfg
            if kind == "crop":
                cfg = dataclasses.replace(cfg, voxel_size=0.0)
            cloud = SceneCloud.from_points(np.asarray(self.reader.scene_cloud(scene)), cfg)
            self._clouds[key] = cloud
            while len(self._clouds) > self.cloud_cache:
                self._clouds.popitem(last=False)
        else:
            self._clouds.move_to_end(key)
        return cloud

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        if not -len(self) <= i < len(self):
            raise IndexError(f"sample {i} out of range for {len(self)} {self.split} samples")
        shard, row = self.rows[i]
        s = self.reader.sample_at(int(shard), int(row))
        if self.perception != "stored":
            for key in ("sap", "sap_mask", "bep", "bep_mask"):
                s.pop(key, None)
        root = s["t0"].astype(np.float64)
        if self.crop_points:
            crop = self._scene_cloud(int(s["scene"]), "crop")
            s["cloud"], s["cloud_mask"] = nearest_points(crop, root, self.crop_points)
        if self.perception == "compute":
            full = self._scene_cloud(int(s["scene"]), "perception")
            yaw = float(rotations.body_heading(rotations.rot6d_to_matrix(s["r0"].astype(np.float64))))
            p = perceive(full, root, yaw)
            s["sap"], s["sap_mask"], s["bep"], s["bep_mask"] = p.sap, p.sap_mask, p.bep, p.bep_mask
        return {k: torch.from_numpy(np.asarray(v)) for k, v in s.items()}

    def __getstate__(self):
        return {**self.__dict__, "_clouds": OrderedDict()}
