"""Measured quality of a generated motion (used by the tests and ``bench/world.py``).

Definitions (all on the body model's vertices/joints of every frame):

* **stance foot skating** (m/frame): for each foot and each pair of
  consecutive frames in which the generator plans that foot in contact,
  the mean horizontal displacement of the foot's vertices that touch the
  scene (signed distance < ``touch`` in both frames); ``skating_p95`` is the
  95th percentile over all such pairs of both feet.
* **penetration** (m): per frame, the depth of the deepest vertex inside
  the scene (``max(0, -sdf)``, floor excluded below ``floor_tolerance``:
  a planted sole sits on the floor within a few mm); ``penetration_p99``
  over frames and ``penetration_max``.
* **continuity**: ``max_joint_step`` = largest frame-to-frame displacement
  of any of the 55 joints (m), ``max_joint_speed`` = that times fps (m/s).
* **annotator agreement**: share of frames where
  :func:`demos_ros.core.states.annotation.annotate` (scene distance, body
  parts) gives the generator's ground-truth state.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable, Mapping

import numpy as np

from demos_ros.core.record import MotionRecord
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig, annotate


@dataclass(frozen=True)
class MotionQuality:
    frames: int
    skating_p95: float        # m/frame
    skating_max: float        # m/frame
    penetration_p99: float    # m
    penetration_max: float    # m
    max_joint_step: float     # m/frame
    max_joint_speed: float    # m/s
    agreement: float          # share of frames, annotator == ground truth
    state_counts: dict        # ground-truth frames per state name

    def as_dict(self) -> dict:
        return asdict(self)


def foot_skating(vertices: np.ndarray, dist: np.ndarray, contact: np.ndarray,
                 parts: Mapping[str, np.ndarray], touch: float = 0.02) -> np.ndarray:
    """Per frame-pair skating values (N,) of both feet (see the module doc).

    ``vertices (T, V, 3)``, ``dist (T, V)`` signed scene distance of every
    vertex, ``contact (T, >=2)`` planned foot contacts (left, right).
    """
    out = []
    for f, name in enumerate(("left_foot", "right_foot")):
        ids = np.asarray(parts[name])
        both = contact[1:, f] & contact[:-1, f]                          # (T-1,)
        if not both.any():
            continue
        k = np.flatnonzero(both)
        a, b = vertices[k][:, ids], vertices[k + 1][:, ids]              # (N, P, 3)
        on = (dist[k][:, ids] < touch) & (dist[k + 1][:, ids] < touch)  # (N, P)
        d = np.linalg.norm(b[..., :2] - a[..., :2], axis=-1)
        n = on.sum(1)
        out.append(np.where(n > 0, (d * on).sum(1) / np.maximum(n, 1), 0.0))
    return np.concatenate(out) if out else np.zeros(0)


def measure(record: MotionRecord, joints: np.ndarray, vertices: np.ndarray,
            scene_distance: Callable[[np.ndarray], np.ndarray], parts: Mapping[str, np.ndarray],
            annotation_cfg: AnnotationConfig = AnnotationConfig(),
            floor_tolerance: float = 0.01) -> MotionQuality:
    """Quality of a procedural ``record`` (its ``labels`` give the planned contacts)
    given its ``joints (T, 55, 3)`` and ``vertices (T, V, 3)``."""
    if record.labels is None:
        raise ValueError("measure: the record has no procedural labels (planned contacts); "
                         "measure motions made by demos_ros.core.procedural.generator")
    T, V, _ = vertices.shape
    dist = np.asarray(scene_distance(vertices.reshape(-1, 3)), dtype=np.float64).reshape(T, V)  # (T, V)
    skate = foot_skating(vertices, dist, record.labels.contact, parts)
    depth = np.maximum(-dist, 0.0)
    # the floor: vertices within floor_tolerance of the floor plane under a planted foot are contact
    depth = np.where(depth < floor_tolerance, 0.0, depth)
    per_frame = depth.max(1)
    step = np.linalg.norm(np.diff(joints, axis=0), axis=-1).max() if T > 1 else 0.0
    ann = annotate(vertices, scene_distance, parts, annotation_cfg, record.fps)
    counts = {s.name: int((record.state == s).sum()) for s in AnchorState}
    return MotionQuality(
        frames=T,
        skating_p95=float(np.percentile(skate, 95)) if len(skate) else 0.0,
        skating_max=float(skate.max()) if len(skate) else 0.0,
        penetration_p99=float(np.percentile(per_frame, 99)),
        penetration_max=float(per_frame.max()),
        max_joint_step=float(step),
        max_joint_speed=float(step * record.fps),
        agreement=float((ann.states == record.state).mean()),
        state_counts=counts,
    )


def summarize(qualities: list[MotionQuality]) -> dict:
    """Frame-weighted summary over several motions (worst case for the maxima)."""
    w = np.array([q.frames for q in qualities], dtype=np.float64)
    counts: dict = {}
    for q in qualities:
        for k, v in q.state_counts.items():
            counts[k] = counts.get(k, 0) + v
    return {
        "motions": len(qualities),
        "frames": int(w.sum()),
        "skating_p95_worst": max(q.skating_p95 for q in qualities),
        "skating_p95_mean": float(np.average([q.skating_p95 for q in qualities], weights=w)),
        "penetration_p99_worst": max(q.penetration_p99 for q in qualities),
        "penetration_max": max(q.penetration_max for q in qualities),
        "max_joint_step": max(q.max_joint_step for q in qualities),
        "max_joint_speed": max(q.max_joint_speed for q in qualities),
        "agreement_mean": float(np.average([q.agreement for q in qualities], weights=w)),
        "agreement_worst": min(q.agreement for q in qualities),
        "state_counts": counts,
    }
