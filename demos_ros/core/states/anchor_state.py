"""The anchor-based states of DEMOS (paper section 3.1, Fig. "annotation").

A pose's state is named after the body parts (*anchors*) that touch the scene
without moving: both feet -> idle, one foot -> locomotion, gluteus -> sitting,
back -> lying.  Poses with no anchor are invalid and excluded from training.
The integer values are the class indices PoseNet predicts (``INVALID`` is
never a class; it marks frames to drop) and the values carried by the body
message's anchor-state constants.
"""
from __future__ import annotations

import enum


class AnchorState(enum.IntEnum):
    IDLE = 0          # both feet anchored, nothing else
    LOCOMOTION = 1    # exactly one foot anchored (and neither gluteus nor back)
    SITTING = 2       # gluteus anchored, back not
    LYING = 3         # back anchored
    INVALID = -1      # none of the above; not used for training/testing


#: Number of trainable state classes (IDLE..LYING), i.e. C of the paper's
#: state probability s_i^c.
NUM_STATES = 4
