"""Write a dataset directory in the format of :mod:`demos_ros.core.dataset.format`.

    w = DatasetWriter(out_dir, cfg, has_latent=False)
    w.add_scene(scene_id, kind, seed, "train", cloud, scene_json)
    w.add_motion(scene_index, record, perception)  # a MotionRecord; windows are cut here
    w.close()                                      # writes the last shards and index.json

Motions are buffered per split; a shard is written (one ``.npy`` per array)
once it holds ``cfg.shard_frames`` frames.  ``index.json`` is written last,
so a directory without it is an unfinished dataset.
"""
from __future__ import annotations

import json
import logging
from collections import Counter
from pathlib import Path
from typing import Optional

import numpy as np

from demos_ros.core.dataset import format as fmt
from demos_ros.core.dataset.config import DatasetConfig
from demos_ros.core.constants import FPS, NUM_STATES, AnchorState
from demos_ros.core.dataset.windows import window_starts
from demos_ros.core.record import MotionRecord

log = logging.getLogger(__name__)


class _ShardBuffer:
    """Arrays of the motions of one split waiting to be written."""

    def __init__(self) -> None:
        self.frames: dict[str, list[np.ndarray]] = {}
        self.motions: dict[str, list] = {}
        self.samples: dict[str, list[np.ndarray]] = {}
        self.num_frames = 0
        self.num_motions = 0
        self.num_samples = 0

    def append(self, group: dict, name: str, value) -> None:
        group.setdefault(name, []).append(value)


class DatasetWriter:
    """Builds one dataset directory; see the module docstring."""

    def __init__(self, out_dir: str | Path, cfg: DatasetConfig = DatasetConfig(), has_latent: bool = False,
                 perception_shape: Optional[tuple[int, int, int]] = None, overwrite: bool = False) -> None:
        self.root = Path(out_dir)
        if (self.root / fmt.INDEX_FILE).exists() and not overwrite:
            raise FileExistsError(f"{self.root} already holds a dataset ({fmt.INDEX_FILE}); "
                                  "choose another --out directory or pass overwrite=True")
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / fmt.INDEX_FILE).unlink(missing_ok=True)
        self.cfg = cfg
        self.has_latent = has_latent
        #: (L1, L2, M) of stored SAP/BEP maps, or None when no maps are stored.
        self.perception_shape = perception_shape
        self.scenes: list[dict] = []
        self.shards: list[dict] = []
        self._buffers = {s: _ShardBuffer() for s in fmt.SPLITS}
        self._shard_count = Counter()
        self.sample_states = {s: Counter() for s in fmt.SPLITS}
        self.motion_kinds = {s: Counter() for s in fmt.SPLITS}
        self._closed = False

    # ----------------------------------------------------------------- scenes
    def add_scene(self, scene_id: str, kind: str, seed: int, split: str, cloud: np.ndarray,
                  scene_json: Optional[str] = None) -> int:
        """Store one scene (its down-sampled cloud (N, 3) once); returns its scene index."""
        if split not in fmt.SPLITS:
            raise fmt.DatasetFormatError(f"split {split!r} is not one of {fmt.SPLITS}")
        cloud = np.ascontiguousarray(cloud, dtype=np.float32)
        if cloud.ndim != 2 or cloud.shape[1] != 3:
            raise fmt.DatasetFormatError(f"scene {scene_id}: cloud must be (N, 3), got {cloud.shape}")
        if any(s["id"] == scene_id for s in self.scenes):
            raise fmt.DatasetFormatError(f"scene {scene_id} was added twice")
        rel = Path(fmt.SCENES_DIR) / scene_id
        (self.root / rel).mkdir(parents=True, exist_ok=True)
        np.save(self.root / rel / "cloud.npy", cloud, allow_pickle=False)
        entry = {"id": scene_id, "kind": kind, "seed": int(seed), "split": split,
                 "cloud": str(rel / "cloud.npy"), "points": int(len(cloud))}
        if scene_json is not None:
            (self.root / rel / "scene.json").write_text(scene_json)
            entry["scene"] = str(rel / "scene.json")
        self.scenes.append(entry)
        return len(self.scenes) - 1

    # ---------------------------------------------------------------- motions
    def add_motion(self, scene_index: int, rec: MotionRecord, perception: Optional[dict] = None) -> int:
        """Store one motion of scene ``scene_index`` and its sample windows.

        ``perception`` (only with ``perception_shape``) maps ``sap``,
        ``sap_mask``, ``bep``, ``bep_mask`` to arrays with one row per window
        start, in the order of :meth:`starts_of`.  Returns the number of samples.
        """
        if not 0 <= scene_index < len(self.scenes):
            raise fmt.DatasetFormatError(f"scene index {scene_index} was not added")
        if self.has_latent and rec.body_latent is None:
            raise fmt.DatasetFormatError("this dataset stores theta_p latents but the motion has none")
        if abs(rec.fps - FPS) > 1e-6:
            raise fmt.DatasetFormatError(f"the motion is {rec.fps} FPS; every dataset is {FPS} FPS "
                                         "(demos_ros.core.constants.FPS)")
        split = self.scenes[scene_index]["split"]
        buf = self._buffers[split]
        starts = self.starts_of(rec)                                  # (S,)
        S = len(starts)
        first = buf.num_frames
        f, m, s = buf.frames, buf.motions, buf.samples
        buf.append(f, "frame_t", rec.t)
        buf.append(f, "frame_r6", rec.r6)
        buf.append(f, "frame_body_pose", rec.body_pose)
        if self.has_latent:
            buf.append(f, "frame_body_latent", rec.body_latent)
        buf.append(f, "frame_hand_pca", rec.hand_pca)
        buf.append(f, "frame_state", rec.state)
        buf.append(f, "frame_phase", rec.phase)
        buf.append(f, "frame_omega", rec.omega)
        buf.append(m, "motion_scene", scene_index)
        buf.append(m, "motion_first_frame", first)
        buf.append(m, "motion_num_frames", len(rec))
        buf.append(m, "motion_betas", rec.betas)
        buf.append(m, "motion_kind", fmt.MOTION_KINDS.index(rec.kind))
        goal = rec.goals()[starts]                                               # (S,) goal frame per sample
        buf.append(s, "sample_motion", np.full(S, buf.num_motions, np.int32))
        buf.append(s, "sample_frame", first + starts)
        buf.append(s, "sample_start", starts.astype(np.int32))
        buf.append(s, "sample_goal_t", rec.t[goal])
        buf.append(s, "sample_goal_r6", rec.r6[goal])
        buf.append(s, "sample_goal_state", rec.state[goal])
        if self.perception_shape is not None:
            if perception is None:
                raise fmt.DatasetFormatError("this dataset stores SAP/BEP maps: pass perception=")
            for key in ("sap", "sap_mask", "bep", "bep_mask"):
                arr = np.asarray(perception[key])
                if arr.shape[0] != S:
                    raise fmt.DatasetFormatError(f"perception {key}: {arr.shape[0]} rows for {S} samples")
                buf.append(s, f"sample_{key}", arr)
        buf.num_frames += len(rec)
        buf.num_motions += 1
        buf.num_samples += S
        self.sample_states[split].update(int(v) for v in rec.state[starts])
        self.motion_kinds[split][rec.kind] += 1
        if buf.num_frames >= self.cfg.shard_frames:
            self._flush(split)
        return S

    def starts_of(self, rec: MotionRecord) -> np.ndarray:
        """Window starts (S,) this writer takes from ``rec``."""
        return window_starts(rec.state, self.cfg.horizon, self.cfg.stride)

    # ----------------------------------------------------------------- shards
    def _flush(self, split: str) -> None:
        buf = self._buffers[split]
        if buf.num_motions == 0:
            return
        rel = Path(split) / f"shard_{self._shard_count[split]:05d}"
        path = self.root / rel
        path.mkdir(parents=True, exist_ok=True)
        flags = self._flags()
        tails = fmt.perception_tails(*self.perception_shape) if self.perception_shape else {}
        counts = {"frame": buf.num_frames, "motion": buf.num_motions, "sample": buf.num_samples}
        for spec in fmt.enabled_arrays(fmt.ALL_ARRAYS, flags):
            group = {"frame": buf.frames, "motion": buf.motions, "sample": buf.samples}[spec.name.split("_")[0]]
            tail = tails.get(spec.name, spec.tail)
            parts = group.get(spec.name, [])
            if spec.name.startswith("motion_"):
                arr = np.asarray(parts, dtype=spec.dtype).reshape((-1,) + tail)
            elif parts:
                arr = np.concatenate([np.asarray(p, dtype=spec.dtype).reshape((-1,) + tail) for p in parts])
            else:
                arr = np.zeros((0,) + tail, spec.dtype)
            fmt.check_array(spec, arr, counts[spec.name.split("_")[0]], str(rel), tail)
            np.save(path / f"{spec.name}.npy", arr, allow_pickle=False)
        self.shards.append({"split": split, "path": str(rel), "frames": buf.num_frames,
                            "motions": buf.num_motions, "samples": buf.num_samples})
        self._shard_count[split] += 1
        self._buffers[split] = _ShardBuffer()

    def _flags(self) -> dict:
        return {"has_latent": self.has_latent, "has_perception": self.perception_shape is not None}

    def counts(self) -> dict:
        """Scenes, motions, frames and samples per split (written and buffered)."""
        out = {}
        for split in fmt.SPLITS:
            done = [s for s in self.shards if s["split"] == split]
            buf = self._buffers[split]
            out[split] = {
                "scenes": sum(1 for s in self.scenes if s["split"] == split),
                "motions": sum(s["motions"] for s in done) + buf.num_motions,
                "frames": sum(s["frames"] for s in done) + buf.num_frames,
                "samples": sum(s["samples"] for s in done) + buf.num_samples,
                "samples_per_state": state_counts(self.sample_states[split]),
                "motions_per_kind": dict(sorted(self.motion_kinds[split].items())),
            }
        return out

    def close(self) -> Path:
        """Write the remaining shards and ``index.json``; returns the index path."""
        if self._closed:
            return self.root / fmt.INDEX_FILE
        for split in fmt.SPLITS:
            self._flush(split)
        index = {
            "format": fmt.FORMAT_NAME, "version": fmt.FORMAT_VERSION,
            "horizon": self.cfg.horizon, "stride": self.cfg.stride, "fps": FPS,
            **self._flags(),
            "perception": (dict(zip(("L1", "L2", "M"), self.perception_shape))
                           if self.perception_shape else None),
            "motion_kinds": list(fmt.MOTION_KINDS),
            "states": {str(int(k)): v for k, v in STATE_NAMES.items()},
            "scenes": self.scenes, "shards": self.shards, "counts": self.counts(),
        }
        path = self.root / fmt.INDEX_FILE
        path.write_text(json.dumps(index, indent=1))
        self._closed = True
        return path


STATE_NAMES = {AnchorState.INVALID: "invalid", AnchorState.IDLE: "idle", AnchorState.LOCOMOTION: "locomotion",
               AnchorState.SITTING: "sitting", AnchorState.LYING: "lying"}


def state_counts(counter: Counter) -> dict[str, int]:
    """{state name: count} for the trainable states (zeros included)."""
    return {STATE_NAMES[k]: int(counter.get(k, 0)) for k in range(NUM_STATES)}
