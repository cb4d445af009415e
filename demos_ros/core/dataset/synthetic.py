"""Simple kinematic motion records for testing and benchmarking the dataset code.

These are NOT the project's motion generator (``demos_ros.core.procedural``): the
body stands still (idle) or glides along a straight line or a planned path at
constant speed with a sinusoidal hip/knee swing, and states and phases are
set by construction.  They exercise every field of the sample format with
known values (positions, headings, states, phases) so that round trips and
window cutting can be checked exactly.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.constants import FPS, NUM_BETAS, NUM_BODY_JOINTS, NUM_HAND_PCA, AnchorState
from demos_ros.core.record import MotionRecord
from demos_ros.core.world.planner import Planner

#: Pelvis height of the stand-in mean body standing on the floor (m).
PELVIS_HEIGHT = 0.95
STEP_TIME = 0.55          # s per step: one gait cycle (two steps) is 1.1 s
HIP, KNEE_L, KNEE_R = 0, 3, 4   # body_pose rows: left hip (joint 1), left/right knee (joints 4, 5)


def _r6_from_yaw(yaw: np.ndarray) -> np.ndarray:
    return rotations.matrix_to_rot6d(rotations.matrix_from_yaw(np.asarray(yaw, np.float64)))   # (T, 6)


def idle_record(T: int, xy=(0.0, 0.0), yaw: float = 0.0, floor_z: float = 0.0,
                betas=None, kind: str = "idle") -> MotionRecord:
    """A body standing still for T frames (state idle, phase 0)."""
    t = np.zeros((T, 3))
    t[:, :2] = xy
    t[:, 2] = floor_z + PELVIS_HEIGHT
    return MotionRecord(
        t=t, r6=_r6_from_yaw(np.full(T, yaw)), betas=np.zeros(NUM_BETAS) if betas is None else betas,
        body_pose=np.zeros((T, NUM_BODY_JOINTS, 3)), hand_pca=np.zeros((T, 2, NUM_HAND_PCA)),
        state=np.full(T, AnchorState.IDLE, np.int8), phase=np.zeros(T), omega=np.zeros(T), kind=kind)


def path_record(points: np.ndarray, floor_z, speed: float = 1.2, fps: float = FPS, idle_before: int = 15,
                idle_after: int = 30, betas=None) -> MotionRecord:
    """Walk along a polyline ``points (P, 2)`` (floor heights ``floor_z`` (P,) or a scalar)
    at ``speed`` m/s, standing idle before and after (the default goal is the arrival)."""
    pts = np.asarray(points, np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])                       # (P,) arc length
    n_walk = max(2, int(np.ceil(s[-1] / speed * fps)) + 1)
    sw = np.linspace(0.0, s[-1], n_walk)                              # (Tw,) arc length per frame
    xy = np.stack([np.interp(sw, s, pts[:, 0]), np.interp(sw, s, pts[:, 1])], 1)   # (Tw, 2)
    z = np.interp(sw, s, np.broadcast_to(np.asarray(floor_z, np.float64), s.shape))
    d = np.gradient(xy, axis=0)
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    xy = np.concatenate([np.repeat(xy[:1], idle_before, 0), xy, np.repeat(xy[-1:], idle_after, 0)])
    z = np.concatenate([np.full(idle_before, z[0]), z, np.full(idle_after, z[-1])])
    yaw = np.concatenate([np.full(idle_before, yaw[0]), yaw, np.full(idle_after, yaw[-1])])
    T = len(xy)
    walking = np.zeros(T, bool)
    walking[idle_before:idle_before + n_walk] = True
    omega = np.where(walking, 1.0 / (2 * STEP_TIME * fps), 0.0)      # (T,) cycles per frame
    phase = np.where(walking, np.mod(np.cumsum(omega) - omega[idle_before], 1.0), 0.0)
    pose = np.zeros((T, NUM_BODY_JOINTS, 3))
    swing = np.sin(2 * np.pi * phase) * walking                       # (T,)
    pose[:, HIP, 0] = -0.35 * swing                                   # left hip flexion
    pose[:, HIP + 1, 0] = 0.35 * swing                                # right hip, opposite
    pose[:, KNEE_L, 0] = 0.5 * np.clip(swing, 0, None)
    pose[:, KNEE_R, 0] = 0.5 * np.clip(-swing, 0, None)
    t = np.concatenate([xy, (z + PELVIS_HEIGHT)[:, None]], 1)
    state = np.where(walking, AnchorState.LOCOMOTION, AnchorState.IDLE).astype(np.int8)
    return MotionRecord(t=t, r6=_r6_from_yaw(yaw), betas=np.zeros(NUM_BETAS) if betas is None else betas,
                        body_pose=pose, hand_pca=np.zeros((T, 2, NUM_HAND_PCA)), state=state, phase=phase,
                        omega=omega, fps=fps, kind="walk")


def straight_walk_record(start, end, speed: float = 1.2, fps: float = FPS, floor_z: float = 0.0,
                         idle_before: int = 15, idle_after: int = 30, betas=None) -> MotionRecord:
    """Walk on a straight line from ``start`` to ``end`` (xy)."""
    return path_record(np.array([start, end], np.float64), floor_z, speed, fps, idle_before, idle_after, betas)


class SyntheticMotionSource:
    """Motions in a scene for measuring the dataset pipeline without the motion generator:
    walks along A* paths between random free floor points, with idle at both ends."""

    name = "synthetic"

    def __init__(self, world_cfg, fps: float = FPS, seconds: float = 10.0) -> None:
        self.world_cfg = world_cfg
        self.fps = fps
        self.seconds = seconds

    def motions(self, scene, count: int, rng: np.random.Generator) -> list[MotionRecord]:
        planner = Planner.from_scene(scene, self.world_cfg.grid, self.world_cfg.planner)
        free = np.argwhere(planner.free)                              # (C, 2) free cells
        out: list[MotionRecord] = []
        tries = 0
        while len(out) < count and tries < 20 * count and len(free):
            tries += 1
            a, b = planner.grid.cell_center(free[rng.choice(len(free), 2)])
            if np.linalg.norm(a - b) < 1.5:
                continue
            path = planner.try_plan(a, b)
            if path is None:
                continue
            speed = float(rng.uniform(0.8, 1.5))
            betas = rng.normal(0.0, 1.0, NUM_BETAS)
            rec = path_record(path.points, path.z, speed, self.fps, idle_before=int(rng.integers(10, 40)),
                              idle_after=int(rng.integers(20, 60)), betas=betas)
            T_max = int(self.seconds * self.fps)
            if len(rec) > T_max:     # keep motions about `seconds` long
                rec = rec.cut(0, T_max)
            out.append(rec)
        return out

