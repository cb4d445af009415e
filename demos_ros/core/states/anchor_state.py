"""The anchor-based states of DEMOS (paper section 3.1, Fig. "annotation").

A pose's state is named after the body parts (*anchors*) that touch the scene
without moving: both feet -> idle, one foot -> locomotion, gluteus -> sitting,
back -> lying.  Poses with no anchor are invalid and excluded from training.
The integer values are the class indices PoseNet predicts (``INVALID`` is
never a class; it marks frames to drop) and the values carried by the body
message's anchor-state constants.
"""
from __future__ import annotations

from demos_ros.core.constants import NUM_STATES, AnchorState

__all__ = ["AnchorState", "NUM_STATES"]
