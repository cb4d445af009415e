"""Training the VPoser-architecture pose prior on a generated dataset's poses (paper §3.1, θp ∈ R^32).

The poses are the ``frame_body_pose`` arrays (21 × 3 axis-angle per frame) of
every stored motion frame: the train split trains, the test split (scenes
never seen in training) validates every epoch and is reported at the end.

    poses = dataset_poses(DatasetReader(root), "train")        # (F, 21, 3) float32
    result = train_prior_on(poses, test_poses, cfg.prior, out_dir, procs)
    errors = prior_errors(result.model, test_poses, BodyModel.from_config())

Files in ``out_dir`` besides the loop's (:mod:`demos_ros.core.train.loop`):
``prior.pt`` (the trained weights as a plain state dict with VPoser v2 names,
read by :meth:`VPoser.from_checkpoint` -- so ``dataset.prior_checkpoint`` takes
it, or real VPoser v2 weights, the same way) and ``prior_eval.json`` (the
encode/decode errors of :func:`prior_errors` on the test split).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Optional

import numpy as np
import torch
from torch.utils.data import Dataset

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel, BodyParams
from demos_ros.core.body.prior import PriorTrainConfig, VPoser, geodesic_angle, prior_losses
from demos_ros.core.constants import NUM_BODY_JOINTS, ROT6D_DIM
from demos_ros.core.dataset.reader import DatasetReader
from demos_ros.core.train.distributed import Processes
from demos_ros.core.train.loop import FitResult, TrainError, fit

NAME = "prior"
WEIGHTS_FILE = f"{NAME}.pt"
EVAL_FILE = f"{NAME}_eval.json"
#: Joints MPJPE is measured on: the pelvis and the 21 body joints the prior poses (SMPL-X 0..21).
NUM_MPJPE_JOINTS = 1 + NUM_BODY_JOINTS


class PoseSet(Dataset):
    """Body poses (F, 21, 3) axis-angle as a Dataset of (21, 3) float32 tensors."""

    def __init__(self, poses: np.ndarray) -> None:
        self.poses = torch.from_numpy(np.ascontiguousarray(poses, dtype=np.float32))  # (F, 21, 3)

    def __len__(self) -> int:
        return self.poses.shape[0]

    def __getitem__(self, i: int) -> torch.Tensor:
        return self.poses[i]


def dataset_poses(reader: DatasetReader, split: str) -> np.ndarray:
    """Every stored frame's body pose of ``split`` -> (F, 21, 3) float32 axis-angle."""
    shards = [sh for sh, e in zip(reader.shards, reader.index["shards"]) if e["split"] == split]
    if not shards:
        return np.zeros((0, NUM_BODY_JOINTS, 3), np.float32)
    return np.concatenate([np.asarray(sh["frame_body_pose"], dtype=np.float32) for sh in shards])


def prior_loss_fn(cfg: PriorTrainConfig):
    """The loop's ``loss_fn`` for the prior: ``prior_losses`` on a (B, 21, 3) batch."""

    def loss_fn(model, pose_body: torch.Tensor):
        R_gt = rotations.axis_angle_to_matrix(pose_body)           # (B, 21, 3, 3)
        return prior_losses(model, pose_body, R_gt, cfg)

    return loss_fn


def train_prior_on(train_poses: np.ndarray, test_poses: Optional[np.ndarray], cfg: PriorTrainConfig,
                   out_dir: os.PathLike | str, procs: Processes = Processes(), *, resume: bool = False,
                   progress: bool = True, meta: Optional[dict] = None) -> FitResult:
    """Train a new prior with the shared loop and write ``prior.pt`` (rank 0)."""
    if len(train_poses) < 2:
        raise TrainError(f"the pose prior needs at least 2 training poses, the dataset has {len(train_poses)}")
    if not np.isfinite(train_poses).all():
        raise TrainError("the training poses contain NaN or inf; regenerate the dataset")
    torch.manual_seed(cfg.seed)                                       # initial weights
    model = VPoser(num_neurons=cfg.num_neurons, latent_dim=cfg.latent_dim, dropout=cfg.dropout)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    val = PoseSet(test_poses) if test_poses is not None and len(test_poses) else None
    result = fit(NAME, model, PoseSet(train_poses), prior_loss_fn(cfg), optimizer, cfg, out_dir, procs,
                 val_set=val, resume=resume, progress=progress,
                 meta={"train_poses": int(len(train_poses)), **(meta or {})})
    if procs.is_main:
        result.model.to("cpu").save(Path(out_dir) / WEIGHTS_FILE)
    return result


@torch.no_grad()
def prior_errors(prior: VPoser, poses: np.ndarray, body_model: Optional[BodyModel] = None,
                 chunk: int = 256) -> dict[str, float]:
    """Encode/decode error of ``prior`` on poses (F, 21, 3): θp = encoder mean, decoded back.

    * ``joint_angle_deg_mean``: geodesic angle between each true and decoded
      joint rotation, mean over the 21 joints and the frames (degrees);
    * ``mpjpe_mm_mean`` / ``_p95`` (with a body model): distance between true
      and decoded positions of the pelvis and 21 body joints, body shape β = 0,
      pelvis at the origin, root unrotated, flat hands (millimetres), mean over
      joints and frames / 95th percentile of the per-frame means.
    """
    prior = prior.eval().to("cpu")
    angles, mpjpe = [], []
    identity = torch.tensor([1.0, 0, 0, 0, 1.0, 0])                   # r = I, 6-D
    for a in range(0, len(poses), chunk):
        P = torch.from_numpy(np.ascontiguousarray(poses[a:a + chunk], dtype=np.float32))   # (B, 21, 3)
        B = P.shape[0]
        R_gt = rotations.axis_angle_to_matrix(P)                                          # (B, 21, 3, 3)
        R_hat = prior.decode_matrot(prior.encode(P).mean)                                 # (B, 21, 3, 3)
        angles.append(geodesic_angle(R_hat, R_gt).mean(dim=1))                           # (B,) rad
        if body_model is not None:
            t = torch.zeros(B, 3)
            r = identity.expand(B, ROT6D_DIM)
            j_gt = body_model.forward(BodyParams(t=t, r=r, body_pose=P)).joints            # (B, 55, 3)
            j_hat = body_model.forward(BodyParams(t=t, r=r, body_pose=rotations.matrix_to_axis_angle(R_hat))).joints
            d = (j_gt[:, :NUM_MPJPE_JOINTS] - j_hat[:, :NUM_MPJPE_JOINTS]).norm(dim=-1)   # (B, 22) m
            mpjpe.append(d.mean(dim=1))                                                   # (B,)
    out = {"frames": int(len(poses)),
           "joint_angle_deg_mean": float(torch.rad2deg(torch.cat(angles)).mean()) if angles else float("nan")}
    if mpjpe:
        m = torch.cat(mpjpe) * 1000.0                                                     # (F,) mm
        out.update(mpjpe_mm_mean=float(m.mean()), mpjpe_mm_p95=float(torch.quantile(m, 0.95)),
                   mpjpe_joints=NUM_MPJPE_JOINTS)
    return out


def write_eval(out_dir: os.PathLike | str, errors: dict, extra: Optional[dict] = None) -> Path:
    """``prior_eval.json`` next to the checkpoint."""
    path = Path(out_dir) / EVAL_FILE
    path.write_text(json.dumps({**(extra or {}), **errors}, indent=1))
    return path
