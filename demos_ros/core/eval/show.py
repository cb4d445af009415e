"""Pictures of a hypothesis: the networks' 2-second motion for a dataset sample beside the recorded one.

    python -m demos_ros.core.eval show --dataset DIR --sample 12 --out /tmp/show [--checkpoints DIR]

For sample ``--sample`` of ``--split`` (default ``test``) the networks
(default: the shipped set, :func:`demos_ros.core.nets.bundle.load_networks`)
predict the route from the recorded goal and the poses along it (z^p = 0, as
in the evaluation), and both motions -- the current frame T followed by the
K = 60 future frames -- are drawn in the sample's scene cloud with the
renderer of :mod:`demos_ros.core.render`:

    OUT/prediction/frame_XXXX.png, OUT/prediction.mp4     the network's motion (state and phase of PoseNet)
    OUT/recorded/frame_XXXX.png,   OUT/recorded.mp4       the recorded motion
    OUT/side_by_side.png                                  first, middle and last frame of both, stacked
    OUT/show.json                                         sample, set, route/pose errors of this sample
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import default_collate

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import FPS, NUM_BODY_JOINTS
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.dataset.torch_dataset import DemosDataset
from demos_ros.core.eval import nets as evalnets
from demos_ros.core.nets.bundle import Networks
from demos_ros.core.nets.inputs import network_inputs
from demos_ros.core.render.cli import write_mp4, write_png
from demos_ros.core.render.draw import FrameRenderer, View, body_geometry, frame_indices

__all__ = ["show_sample"]


def _draw(points, motion: dict, title: str, body: BodyModel, out: Path, every: int, view: View) -> list[np.ndarray]:
    """PNG frames of ``motion`` (t, r6, betas, body_pose, hand_pca, state, phase; T frames) into ``out``."""
    T = len(motion["t"])
    idx = list(frame_indices(T, every, None))
    sel = np.asarray(idx)
    verts, joints = body_geometry(body, motion["t"][sel], motion["r6"][sel], motion["betas"],
                                  motion["body_pose"][sel], motion["hand_pca"][sel])
    yaw = np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(np.asarray(motion["r6"], np.float64))))
    out.mkdir(parents=True, exist_ok=True)
    fr = FrameRenderer(points, motion["t"], view, title, faces=body.faces)
    images = []
    for k, f in enumerate(idx):
        img = fr.draw(f, verts[k], joints[k], float(yaw[f]), int(motion["state"][f]), float(motion["phase"][f]),
                      extra=f"frame T+{f}")
        write_png(out / f"frame_{k:04d}.png", img)
        images.append(img)
    fr.close()
    return images


def show_sample(reader: DatasetReader, split: str, sample: int, nets: Networks, body: BodyModel, out: Path,
                every: int = 3, view: View = View()) -> dict:
    """Draw the networks' motion and the recorded one for ``sample``; returns what ``show.json`` holds."""
    ds = DemosDataset(reader.root, split, crop_points=nets.num_points,
                      perception="stored" if reader.has_perception else "compute")
    if not 0 <= sample < len(ds):
        raise IndexError(f"--sample {sample} out of range: the {split} split has {len(ds)} samples")
    s = ds[sample]
    batch = default_collate([s])
    x, frame = network_inputs(batch, nets.prior, nets.num_points)
    m = evalnets.predict(nets, x, frame)
    with torch.no_grad():
        aa = nets.prior.decode(torch.from_numpy(m.latent[0])).reshape(-1, NUM_BODY_JOINTS, 3).numpy()   # (K, 21, 3)
    first = lambda a: np.asarray(a)[None]  # noqa: E731
    pred = {"t": np.concatenate([first(s["t0"]), m.t[0]]), "r6": np.concatenate([first(s["r0"]), m.r6[0]]),
            "betas": np.asarray(s["betas"]), "body_pose": np.concatenate([first(s["pose0"]), aa]),
            "hand_pca": np.concatenate([first(s["hand0"]), m.hand[0]]),
            "state": np.concatenate([[int(s["state0"])], m.state[0]]),
            "phase": np.concatenate([[float(s["phase0"])], m.phase[0]])}
    rec = {"t": np.concatenate([first(s["t0"]), s["route_t"]]), "r6": np.concatenate([first(s["r0"]), s["route_r"]]),
           "betas": np.asarray(s["betas"]), "body_pose": np.concatenate([first(s["pose0"]), s["pose"]]),
           "hand_pca": np.concatenate([first(s["hand0"]), s["hand"]]),
           "state": np.concatenate([[int(s["state0"])], s["state"]]),
           "phase": np.concatenate([[float(s["phase0"])], s["phase"]])}
    points = np.asarray(reader.scene_cloud(int(s["scene"])))
    scene_id = reader.scenes[int(s["scene"])]["id"]
    out.mkdir(parents=True, exist_ok=True)
    videos = {}
    strips = []
    for name, motion in (("prediction", pred), ("recorded", rec)):
        title = f"{scene_id} {split} sample {sample}: {name}" + (f" ({nets.name})" if name == "prediction" else "")
        images = _draw(points, motion, title, body, out / name, every, view)
        video = write_mp4(out / f"{name}.mp4", images, FPS / every)
        videos[name] = None if video is None else str(video)
        strips.append(np.concatenate([images[0], images[len(images) // 2], images[-1]], axis=1))
    write_png(out / "side_by_side.png", np.concatenate(strips, axis=0))
    info = {"dataset": str(reader.root), "split": split, "sample": sample, "scene": scene_id,
            "networks": str(nets.directory), "videos": videos,
            "transl_l1_m": float(np.abs(pred["t"][1:] - rec["t"][1:]).mean()),
            "final_position_error_m": float(np.linalg.norm(pred["t"][-1] - rec["t"][-1])),
            "goal_distance_m": float(np.linalg.norm(np.asarray(s["goal_t"]) - np.asarray(s["t0"]))),
            "predicted_states": np.bincount(pred["state"][1:], minlength=4).tolist(),
            "recorded_states": np.bincount(rec["state"][1:].astype(np.int64), minlength=4).tolist()}
    (out / "show.json").write_text(json.dumps(info, indent=1) + "\n")
    return info
