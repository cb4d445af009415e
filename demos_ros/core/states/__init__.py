"""Anchor-based state annotation and locomotion phase (paper section 3.1)."""
from demos_ros.core.states.anchor_state import NUM_STATES, AnchorState
from demos_ros.core.states.annotation import (
    ANCHOR_PARTS,
    Annotation,
    AnnotationConfig,
    annotate,
)
from demos_ros.core.states.scene_distance import grid_sdf_distance, point_cloud_distance

__all__ = [
    "ANCHOR_PARTS",
    "AnchorState",
    "Annotation",
    "AnnotationConfig",
    "NUM_STATES",
    "annotate",
    "grid_sdf_distance",
    "point_cloud_distance",
]
