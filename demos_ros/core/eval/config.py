"""Settings of the evaluation (``config/eval.yaml``, section ``eval``).

Every threshold a metric of :mod:`demos_ros.core.eval` needs is here, with
its unit and, where the paper has one, the paper's value.  Entry points load
it with ``EvalConfig.from_config()``; the metric functions take plain numbers
and the driver takes this typed object.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterable

from demos_ros.core.config import load_section


@dataclass(frozen=True)
class EvalConfig:
    """Tolerances and thresholds of the metrics (paper §4, Evaluation Metrics)."""

    # Contact (PSI, Zhang et al. 2020): a body is in contact when at least one of
    # its vertices has a scene signed distance below this (m).  PSI's literal rule
    # is 0 (a vertex on or inside a surface); 0.02 also counts a body whose sole
    # hovers within 2 cm of the floor, the usual tolerance of a fitted or
    # synthesised body on a scanned floor.
    contact_tolerance: float = 0.02
    # Foot contact for foot skating: a foot touches the floor while its foot joint
    # (SMPL-X joint left_foot / right_foot, the ball of the foot) is less than this
    # far above the surface under it (m).  The joint is 0.024 m above the sole at
    # rest on the stand-in body, so 0.05 keeps a planted foot and drops a swing.
    foot_contact_height: float = 0.05
    # Height of the floor (m) where no scene distance is given (then foot height =
    # z - floor_height); with a scene, foot height is the scene distance at the joint.
    floor_height: float = 0.0
    # Fréchet distance of route + pose windows: every this-many frames of the
    # K-frame window enter the feature (60 / 10 = 6 frames), which keeps the
    # feature dimension below the number of test windows.
    fd_frame_stride: int = 10
    # Standard deviations below this (feature units) count as zero when features
    # are standardised by the ground truth's statistics (such a feature is only centred).
    fd_min_std: float = 1e-6
    # Samples drawn per condition for the sampling diversity of GoalNet / PoseNet.
    diversity_samples: int = 10
    # Body-model pass over the evaluated frames: bodies per chunk (memory: a chunk
    # of 480 bodies holds 480 x 10 475 x 3 float32 vertices, 60 MB).
    body_chunk: int = 480

    def __post_init__(self) -> None:
        if self.contact_tolerance < 0 or self.foot_contact_height <= 0:
            raise ValueError("eval: contact_tolerance >= 0 and foot_contact_height > 0 (m)")
        if self.fd_frame_stride < 1 or self.diversity_samples < 2 or self.body_chunk < 1:
            raise ValueError("eval: fd_frame_stride >= 1, diversity_samples >= 2, body_chunk >= 1")
        if self.fd_min_std <= 0:
            raise ValueError("eval: fd_min_std > 0")

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "EvalConfig":
        """Load section ``eval`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "eval", paths, overrides)
