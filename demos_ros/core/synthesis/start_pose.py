"""The body a synthesis starts from: quiet standing, as the training motions stand.

The networks learnt from the procedural motions, whose idle frames stand with the knees
slightly bent and the arms down (:func:`demos_ros.core.procedural.stand.standing_frame`);
SMPL-X's zero pose is a T-pose they never saw.  :func:`standing_start` gives that
standing pose for a body shape: its axis-angle body pose and its pelvis height above the
floor, computed once per shape (a few ms).
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.skeleton import Skeleton
from demos_ros.core.procedural.stand import stand_at, standing_frame

__all__ = ["standing_start"]


def standing_start(body_model: BodyModel, betas: np.ndarray, cfg: MotionConfig = MotionConfig()
                   ) -> tuple[np.ndarray, float]:
    """(body_pose (21, 3) axis-angle, pelvis height above the floor in m) of quiet standing for ``betas`` (10,)."""
    sk = Skeleton.from_model(body_model, np.asarray(betas, np.float64), part_vertex_ids(body_model))
    track = standing_frame(sk, cfg, stand_at(sk, (0.0, 0.0), 0.0, 0.0))
    local, _ = solve_track(track, sk)
    return to_smplx_body_pose(local)[0].astype(np.float64), float(track.t[0, 2])
