"""The networks' inputs for live bodies in a live cloud, built as the training samples were.

A training sample (:mod:`demos_ros.core.dataset.torch_dataset`) gives the
networks the K1 stored scene points nearest to the current pelvis, from the
scene cloud voxel down-sampled at ``dataset.cloud_voxel`` (0.05 m), and the
SAP/BEP maps computed by :func:`demos_ros.core.perception.perceive_batch` on
the cloud at the perception voxel (``perception.voxel_size``, 0.1 m).  A live
tick must show them the same densities, so :class:`TickScene` keeps one
:class:`~demos_ros.core.perception.SceneCloud` of each, built once per new
cloud; :func:`tick_inputs` then makes the dict a DemosDataset batch holds for
B bodies and hands it to :func:`demos_ros.core.nets.inputs.network_inputs`
(one conversion into the body frame for training and synthesis alike).

    scene = TickScene.from_points(points, perception_cfg, crop_voxel=0.05)   # once per cloud
    x, frame = tick_inputs(scene, bodies, goal_t, goal_r, num_points=2500)  # every tick
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from demos_ros.core import point_kernels, rotations
from demos_ros.core.constants import BODY_LATENT_DIM, HAND_PCA_DIM, NUM_BETAS
from demos_ros.core.dataset.torch_dataset import nearest_points
from demos_ros.core.nets.inputs import BodyFrame, NetInputs, network_inputs
from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive_batch
from demos_ros.core.perception.cloud import as_soa, check_coordinate_range, nests, voxel_downsample_indices
from demos_ros.core.synthesis.stages import drain

__all__ = ["SCENE_STAGES", "BodyState", "TickScene", "tick_inputs"]

#: yields of :meth:`TickScene.from_points_stages` before it returns the scene
SCENE_STAGES = 2


@dataclass(frozen=True)
class BodyState:
    """B current bodies (the execution frames) as the networks read them, world frame."""

    t: np.ndarray          # (B, 3) pelvis, m
    r6: np.ndarray         # (B, 6) root orientation, 6-D
    betas: np.ndarray      # (B, 10) β
    latent: np.ndarray     # (B, 32) θp
    hand: np.ndarray       # (B, 24) θh, left then right PCA
    phase: np.ndarray      # (B,) p in [0, 1)

    def __post_init__(self) -> None:
        B = np.shape(self.t)[0]
        want = {"t": (B, 3), "r6": (B, 6), "betas": (B, NUM_BETAS), "latent": (B, BODY_LATENT_DIM),
                "hand": (B, HAND_PCA_DIM), "phase": (B,)}
        for name, shape in want.items():
            v = np.asarray(getattr(self, name))
            if v.shape != shape:
                raise ValueError(f"BodyState.{name}: expected shape {shape}, got {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"BodyState.{name}: holds NaN or inf")

    def __len__(self) -> int:
        return int(np.shape(self.t)[0])


@dataclass(frozen=True)
class TickScene:
    """One cloud, indexed twice: at the perception voxel (maps) and at the training crop voxel (points)."""

    perception: SceneCloud      # perception_cfg's voxel (SAP, BEP)
    crop: SceneCloud            # crop_voxel (the K1 nearest points of f_p)
    cfg: PerceptionConfig

    @classmethod
    def from_points(cls, points: np.ndarray, cfg: PerceptionConfig = PerceptionConfig(),
                    crop_voxel: float = 0.05) -> "TickScene":
        """Index an (N, 3) cloud of finite points; ``crop_voxel`` = ``dataset.cloud_voxel`` of the
        training data.

        When the perception voxel is a power-of-two multiple of ``crop_voxel`` (0.1 = 2 x 0.05 m)
        the perception cloud is down-sampled from the crop cloud, not from all N points: the
        voxels nest, so the kept points are the same (``perception.cloud.nests``) -- as the
        training maps were made from the stored 0.05 m cloud -- for one pass over N instead of two.
        """
        return drain(cls.from_points_stages(points, cfg, crop_voxel))

    @classmethod
    def from_points_stages(cls, points: np.ndarray, cfg: PerceptionConfig = PerceptionConfig(),
                           crop_voxel: float = 0.05):
        """:meth:`from_points` (``points`` (N, 3), or its (x, y, z) columns) as a generator of
        :data:`SCENE_STAGES` stages (it yields None after the crop voxel pass and after the
        perception cloud, and returns the TickScene): the same code, so advancing it a stage per
        tick gives the same scene."""
        if isinstance(points, tuple):                                    # (x, y, z) columns: no copy
            x, y, z = as_soa(x=points[0], y=points[1], z=points[2])      # (N,) float32 each
        else:
            x, y, z = as_soa(points=points)                              # one copy of an (N, 3) cloud
        crop = (x, y, z)
        if crop_voxel > 0 and len(x):
            bounds = tuple((float(a.min()), float(a.max())) for a in (x, y, z))
            idx = voxel_downsample_indices(x, y, z, crop_voxel, bounds=bounds)   # (N',) input order
            check_coordinate_range(bounds, cfg.max_coordinate)
            crop = point_kernels.gather_xyz(x, y, z, idx)
        yield                                       # stage 1: the crop voxel pass over the N points
        source = (x, y, z)
        if crop_voxel > 0 and cfg.voxel_size > 0 and nests(crop_voxel, cfg.voxel_size):
            source = crop                           # the same voxels at cfg.voxel_size, from N' points
        perception = SceneCloud(*source, cfg)
        yield                                       # stage 2: the perception cloud and its index
        return cls(perception, SceneCloud(*crop, dataclasses.replace(cfg, voxel_size=0.0)), cfg)


def tick_inputs(scene: TickScene, bodies: BodyState, goal_t: Optional[np.ndarray] = None,
                goal_r: Optional[np.ndarray] = None, num_points: int = 2500,
                use_maps: bool = True) -> tuple[NetInputs, BodyFrame]:
    """NetInputs and body frames of B bodies in ``scene`` (goal ``(B, 3)``, ``(B, 6)`` world, optional).

    The maps are computed at every body's pelvis and heading (one
    ``perceive_batch`` call); the point crop per body (``cloud.knn``).
    """
    B = len(bodies)
    t0 = np.asarray(bodies.t, np.float64)
    yaw = np.asarray(rotations.body_heading(rotations.rot6d_to_matrix(np.asarray(bodies.r6, np.float64))))
    batch = {"t0": bodies.t, "r0": bodies.r6, "betas": bodies.betas, "latent0": bodies.latent,
             "hand0": bodies.hand, "phase0": bodies.phase}
    if goal_t is not None:
        batch["goal_t"], batch["goal_r"] = goal_t, goal_r
    if use_maps:
        p = perceive_batch(scene.perception, t0, yaw, scene.cfg)
        batch.update(sap=p.sap, sap_mask=p.sap_mask, bep=p.bep, bep_mask=p.bep_mask)
    if num_points > 0:
        crops = [nearest_points(scene.crop, t0[b], num_points) for b in range(B)]   # B <= a few bodies
        batch["cloud"] = np.stack([c[0] for c in crops])                       # (B, P, 3)
        batch["cloud_mask"] = np.stack([c[1] for c in crops])                  # (B, P)
    tensors = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in batch.items()}
    return network_inputs(tensors, None, num_points)
