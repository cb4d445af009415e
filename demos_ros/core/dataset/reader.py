"""Read a dataset directory (format: :mod:`demos_ros.core.dataset.format`).

    ds = DatasetReader("/data/demos")
    len(ds.split_index("train"))
    s = ds.sample("train", 0)      # dict of numpy arrays, see Sample below
    cloud = ds.scene_cloud(s["scene"])
    rec = ds.motion(0, 0)          # a whole stored motion: demos_ros.core.record.MotionRecord

Arrays are memory-mapped (``np.load(mmap_mode="r")``) on first use, in the
process that uses them, so a reader can be handed to DataLoader workers
(pickling drops the open maps; every worker maps the files itself).

A sample as returned by :meth:`DatasetReader.sample` (K = horizon = 60):

=============  ===========  =======  ===================================================
key            shape        dtype    meaning
=============  ===========  =======  ===================================================
scene          ()           int64    scene index (``reader.scenes[scene]["id"]``)
start          ()           int64    current frame T inside its motion
t0             (3,)         float32  current pelvis position t, world, m
r0             (6,)         float32  current root orientation r, 6-D
betas          (10,)        float32  beta
pose0          (21, 3)      float32  current body pose, axis-angle, rad
latent0        (32,)        float32  current theta_p (only when the dataset has latents)
hand0          (2, 12)      float32  current theta_h
state0         ()           int64    current anchor state (0..3)
phase0         ()           float32  current phase
omega0         ()           float32  current phase step
goal_t         (3,)         float32  t_G, world, m
goal_r         (6,)         float32  r_G, 6-D
goal_state     ()           int64    anchor state at the goal
route_t        (K, 3)       float32  future pelvis positions t_{T+1..T+K}, world, m
route_r        (K, 6)       float32  future root orientations, 6-D
pose           (K, 21, 3)   float32  future body poses, axis-angle
latent         (K, 32)      float32  future theta_p (only with latents)
hand           (K, 2, 12)   float32  future theta_h
state          (K,)         int64    future anchor states (0..3, never invalid)
phase          (K,)         float32  future phases in [0, 1)
omega          (K,)         float32  future phase steps
sap, sap_mask  (L1, L2)     f32/bool stored SAP map at the current body (with perception)
bep, bep_mask  (M, M)       f32/bool stored BEP map (with perception)
=============  ===========  =======  ===================================================
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import numpy as np

from demos_ros.core.dataset import format as fmt
from demos_ros.core.record import MotionRecord
from demos_ros.core.world.scene import Scene


class _Shard:
    """Lazily memory-mapped arrays of one shard directory."""

    def __init__(self, root: Path, entry: dict, flags: dict, tails: dict) -> None:
        self.path = root / entry["path"]
        self.entry = entry
        self.flags = flags
        self.tails = tails
        self._arrays: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        arr = self._arrays.get(name)
        if arr is None:
            spec = fmt.ARRAY_BY_NAME[name]
            if spec.optional and not self.flags.get(spec.optional):
                raise KeyError(f"{name} is not stored in this dataset ({spec.optional} is false)")
            file = self.path / f"{name}.npy"
            if not file.is_file():
                raise fmt.DatasetFormatError(f"{file} is missing; the dataset is incomplete, regenerate it")
            arr = np.load(file, mmap_mode="r", allow_pickle=False)
            count = self.entry[{"frame": "frames", "motion": "motions", "sample": "samples"}[name.split("_")[0]]]
            fmt.check_array(spec, arr, count, self.entry["path"], self.tails.get(name))
            self._arrays[name] = arr
        return arr

    def __getstate__(self):
        return {**self.__dict__, "_arrays": {}}


class DatasetReader:
    """Index, shards and scene clouds of one dataset directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        file = self.root / fmt.INDEX_FILE
        if not file.is_file():
            raise fmt.DatasetFormatError(
                f"{self.root} has no {fmt.INDEX_FILE}: not a dataset, or its generation did not finish; "
                "run `python -m demos_ros.core.dataset generate --out DIR ...`")
        index = json.loads(file.read_text())
        if index.get("format") != fmt.FORMAT_NAME or index.get("version") != fmt.FORMAT_VERSION:
            raise fmt.DatasetFormatError(
                f"{file}: format {index.get('format')!r} version {index.get('version')!r}; this reader "
                f"reads {fmt.FORMAT_NAME!r} version {fmt.FORMAT_VERSION}; regenerate the dataset")
        self.index = index
        self.horizon = int(index["horizon"])
        self.stride = int(index["stride"])
        self.fps = float(index["fps"])
        self.has_latent = bool(index["has_latent"])
        self.has_perception = bool(index["has_perception"])
        self.scenes: list[dict] = index["scenes"]
        flags = {"has_latent": self.has_latent, "has_perception": self.has_perception}
        p = index.get("perception")
        tails = fmt.perception_tails(p["L1"], p["L2"], p["M"]) if p else {}
        self.shards = [_Shard(self.root, e, flags, tails) for e in index["shards"]]
        self._clouds: dict[int, np.ndarray] = {}
        self._split_index: dict[str, np.ndarray] = {}

    @property
    def manifest(self) -> Optional[dict]:
        file = self.root / fmt.MANIFEST_FILE
        return json.loads(file.read_text()) if file.is_file() else None

    def split_index(self, split: str) -> np.ndarray:
        """(S, 2) int64 rows (shard number, sample row) of every sample of ``split``."""
        if split not in fmt.SPLITS:
            raise fmt.DatasetFormatError(f"split {split!r} is not one of {fmt.SPLITS}")
        idx = self._split_index.get(split)
        if idx is None:
            rows = [np.stack([np.full(e["samples"], k, np.int64), np.arange(e["samples"], dtype=np.int64)], 1)
                    for k, e in enumerate(self.index["shards"]) if e["split"] == split]
            idx = np.concatenate(rows) if rows else np.zeros((0, 2), np.int64)
            self._split_index[split] = idx
        return idx

    def scene_cloud(self, scene: int) -> np.ndarray:
        """(N, 3) float32 memory-mapped down-sampled scan cloud of scene index ``scene``."""
        cloud = self._clouds.get(scene)
        if cloud is None:
            cloud = np.load(self.root / self.scenes[scene]["cloud"], mmap_mode="r", allow_pickle=False)
            if cloud.dtype != np.float32 or cloud.ndim != 2 or cloud.shape[1] != 3:
                raise fmt.DatasetFormatError(f"scene {self.scenes[scene]['id']}: cloud.npy is {cloud.dtype} "
                                             f"{cloud.shape}, expected float32 (N, 3)")
            self._clouds[scene] = cloud
        return cloud

    def scene_description(self, scene: int):
        """The stored :class:`demos_ros.core.world.scene.Scene` of scene index ``scene``."""
        rel = self.scenes[scene].get("scene")
        if rel is None:
            raise fmt.DatasetFormatError(f"scene {self.scenes[scene]['id']} has no scene.json stored")
        return Scene.from_file(self.root / rel)

    def sample_at(self, shard: int, row: int) -> dict[str, np.ndarray]:
        """The sample in row ``row`` of shard number ``shard`` (see the module docstring)."""
        sh = self.shards[shard]
        K = self.horizon
        f = int(sh["sample_frame"][row])
        w = slice(f, f + K + 1)                                       # current frame + K future frames
        motion = int(sh["sample_motion"][row])
        t, r6 = np.array(sh["frame_t"][w]), np.array(sh["frame_r6"][w])          # (K+1, 3), (K+1, 6)
        pose, hand = np.array(sh["frame_body_pose"][w]), np.array(sh["frame_hand_pca"][w])
        state = np.array(sh["frame_state"][w], dtype=np.int64)                   # (K+1,)
        phase, omega = np.array(sh["frame_phase"][w]), np.array(sh["frame_omega"][w])
        out = {
            "scene": np.int64(sh["motion_scene"][motion]),
            "start": np.int64(sh["sample_start"][row]),
            "t0": t[0], "r0": r6[0], "betas": np.array(sh["motion_betas"][motion]),
            "pose0": pose[0], "hand0": hand[0],
            "state0": state[0], "phase0": phase[0], "omega0": omega[0],
            "goal_t": np.array(sh["sample_goal_t"][row]), "goal_r": np.array(sh["sample_goal_r6"][row]),
            "goal_state": np.int64(sh["sample_goal_state"][row]),
            "route_t": t[1:], "route_r": r6[1:], "pose": pose[1:], "hand": hand[1:],
            "state": state[1:], "phase": phase[1:], "omega": omega[1:],
        }
        if self.has_latent:
            lat = np.array(sh["frame_body_latent"][w])                           # (K+1, 32)
            out["latent0"], out["latent"] = lat[0], lat[1:]
        if self.has_perception:
            for key in ("sap", "sap_mask", "bep", "bep_mask"):
                out[key] = np.array(sh[f"sample_{key}"][row])
        return out

    def sample(self, split: str, i: int) -> dict[str, np.ndarray]:
        """Sample ``i`` of ``split``."""
        shard, row = self.split_index(split)[i]
        return self.sample_at(int(shard), int(row))

    def motion(self, shard: int, motion: int) -> MotionRecord:
        """Every frame of one stored motion of shard number ``shard`` as a record
        (its scene: :meth:`motion_scene`)."""
        sh = self.shards[shard]
        a = int(sh["motion_first_frame"][motion])
        w = slice(a, a + int(sh["motion_num_frames"][motion]))
        frames = {k: np.array(sh[f"frame_{k}"][w]) for k in ("t", "r6", "body_pose", "hand_pca", "state",
                                                              "phase", "omega")}
        latent = np.array(sh["frame_body_latent"][w]) if self.has_latent else None
        return MotionRecord(**frames, betas=np.array(sh["motion_betas"][motion]), body_latent=latent,
                            fps=self.fps, kind=fmt.MOTION_KINDS[int(sh["motion_kind"][motion])])

    def motion_scene(self, shard: int, motion: int) -> int:
        """Scene index (``reader.scenes[i]``) of one stored motion."""
        return int(self.shards[shard]["motion_scene"][motion])

    def __getstate__(self):
        return {**self.__dict__, "_clouds": {}}
