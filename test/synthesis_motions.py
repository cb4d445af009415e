"""Latent motions for the synthesis tests: straight walks, random poses, given headings."""
import numpy as np

from demos_ros.core.constants import HORIZON, FPS
from demos_ros.core.rotations import matrix_from_yaw, matrix_to_rot6d
from demos_ros.core.synthesis.latent import LatentMotion


def walk(B=1, K=HORIZON, speed=1.2, yaw=0.0, origin=(0.0, 0.0, 0.9), seed=0, phase0=0.0):
    """B bodies walking straight along ``yaw`` at ``speed`` m/s from ``origin``, random poses."""
    rng = np.random.default_rng(seed)
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (B,))
    tau = np.arange(K) / FPS                                                   # (K,) s
    heading = np.stack([np.cos(yaw), np.sin(yaw), np.zeros(B)], axis=-1)       # (B, 3)
    t = np.asarray(origin, dtype=float) + speed * tau[None, :, None] * heading[:, None]   # (B, K, 3)
    r6 = np.broadcast_to(matrix_to_rot6d(matrix_from_yaw(yaw))[:, None], (B, K, 6)).copy()
    pose = rng.normal(size=(B, K, 56))
    logits = rng.normal(size=(B, K, 4))
    prob = np.exp(logits) / np.exp(logits).sum(-1, keepdims=True)
    phase = np.mod(phase0 + 0.03 * np.arange(K), 1.0)[None].repeat(B, 0)
    return LatentMotion(t, r6, pose, prob, phase)
