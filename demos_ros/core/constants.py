"""The sizes and codes every part of demos_ros agrees on, defined once.

Frame rate, horizon, SMPL-X joint and parameter counts, the pose-prior and
hand-PCA sizes and the anchor-state codes.  Counts that follow from others are
derived here (``NUM_JOINTS = 1 + NUM_BODY_JOINTS + …``); every other module
imports them instead of writing the number again.  Symbols are the paper's
(DEMOS §3): β body shape, θp pose latent, θh hand pose, k latent-buffer
horizon.
"""
from __future__ import annotations

import enum

# --- time -------------------------------------------------------------------
FPS = 30.0                    # frames per second of every motion, stream and message
HORIZON = 60                  # k: frames of the latent motion buffer S̈_T and of a hypothesis Ŝ_T (2 s)

# --- SMPL-X kinematic tree ----------------------------------------------------
NUM_BODY_JOINTS = 21          # joints 1..21 (pelvis excluded): the 21 x 3 body pose
NUM_HAND_JOINTS = 15          # per hand: 5 fingers x 3 joints
NUM_FACE_JOINTS = 3           # jaw, left eye, right eye
NUM_FINGERS = 5
JOINTS_PER_FINGER = NUM_HAND_JOINTS // NUM_FINGERS            # 3
NUM_JOINTS = 1 + NUM_BODY_JOINTS + NUM_FACE_JOINTS + 2 * NUM_HAND_JOINTS  # 55
NUM_POSE_JOINTS = NUM_JOINTS - 1                              # joints with a pose-corrective basis
POSEDIRS_DIM = NUM_POSE_JOINTS * 9                            # 486: (R - I) entries of every non-root joint
NUM_VERTICES = 10475          # SMPL-X mesh vertices

# --- body parameters ----------------------------------------------------------
NUM_BETAS = 10                # β ∈ R^10
BODY_POSE_DIM = NUM_BODY_JOINTS * 3                           # 63: axis-angle body pose
BODY_LATENT_DIM = 32          # θp ∈ R^32, pose-prior (VPoser-style) latent
NUM_HAND_PCA = 12             # hand PCA components per hand
HAND_PCA_DIM = 2 * NUM_HAND_PCA                               # θh ∈ R^24, both hands
ROT6D_DIM = 6                 # r: 6-D rotation (first two columns of R)
START_POSE_DIM = BODY_LATENT_DIM + HAND_PCA_DIM               # f_sp ∈ R^56 = θp ⊕ θh


# --- anchor states (§3.1) ---------------------------------------------------------
class AnchorState(enum.IntEnum):
    """A pose's state, named after the body parts (*anchors*) touching the scene
    without moving.  The values are PoseNet's class indices and the body
    message's ``STATE_*`` constants; ``INVALID`` is never a class, it marks
    frames dropped from training."""

    IDLE = 0          # both feet anchored, nothing else
    LOCOMOTION = 1    # exactly one foot anchored (and neither gluteus nor back)
    SITTING = 2       # gluteus anchored, back not
    LYING = 3         # back anchored
    INVALID = -1      # none of the above


NUM_STATES = 4                # C: trainable state classes IDLE..LYING
