"""Projection-based local scene perception (PBLSP, paper §3.2).

Spherical Angular Perception (SAP, ``spherical.py``) and BEV Elevation
Perception (BEP, ``bev.py``) around the body root, on a scene cloud that is
down-sampled and indexed once per message (``cloud.py``) and queried every
tick (``pblsp.perceive`` / ``pblsp.perceive_batch``).
"""
from demos_ros.core.perception.cloud import CloudError, SceneCloud, voxel_downsample, voxel_downsample_indices
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.pblsp import Perception, PerceptionBatch, PoseError, perceive, perceive_batch

__all__ = [
    "CloudError",
    "Perception",
    "PerceptionBatch",
    "PerceptionConfig",
    "PoseError",
    "SceneCloud",
    "perceive",
    "perceive_batch",
    "voxel_downsample",
    "voxel_downsample_indices",
]
