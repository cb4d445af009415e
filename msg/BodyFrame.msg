# One SMPL-X body at one instant: the parameters DEMOS synthesises (paper §3.1:
# t ∈ R^3, r ∈ R^6, β ∈ R^10, θp ∈ R^32, θh ∈ R^24), decoded forms for avatar
# drivers that do not run a pose prior, and the anchor state/phase.
#
# World frame: header.frame_id, REP-103 (metres, right-handed, z up).
# Body frame (REP-103 body convention): x forward, y left, z up.
# SMPL-X's own canonical frame is y up, facing +z, body-left +x. demos_ros maps
# it onto the body frame with the fixed rotation
#     R_world_from_smplx = [[0, 0, 1],
#                           [1, 0, 0],
#                           [0, 1, 0]]
# so a body with identity root orientation stands upright facing world +x.
# Root orientation below is the WORLD orientation of the pelvis frame in the
# body convention; to drive an SMPL-X model in its own frame use
#     global_orient = R_world_from_smplx^T * R_root * R_world_from_smplx.
# All rotations are right-handed; axis-angle vectors are axis * angle (rad).

# Anchor states (which body parts are anchored to the scene, paper §3.1)
uint8 STATE_IDLE = 0        # both feet anchored
uint8 STATE_LOCOMOTION = 1  # exactly one foot anchored
uint8 STATE_SITTING = 2     # gluteus anchored, back not
uint8 STATE_LYING = 3       # back anchored

std_msgs/Header header      # stamp: time of this frame; frame_id: world frame
string body_id              # stable id of the synthesised body, e.g. "demos_0"
uint32 frame_index          # index in the synthesised sequence (frame_rate Hz)

float32[10] betas           # β: SMPL-X shape coefficients (unitless, first 10)

# Root (pelvis joint) pose in the world frame. position = t (m), the world
# position of the SMPL-X pelvis joint (not of the model origin); orientation =
# the same rotation as root_orient_6d / root_orient_axis_angle, as a unit quaternion.
geometry_msgs/Pose root_pose
# r: 6-D continuous rotation (Zhou et al. 2019): the first two COLUMNS of the
# rotation matrix, [R00 R10 R20 R01 R11 R21]. Unitless.
float32[6] root_orient_6d
float32[3] root_orient_axis_angle  # same rotation, axis * angle (rad)

# θp: body pose as the 32-d VPoser-style latent of the pose prior the node runs.
float32[32] body_pose_latent
# θp decoded: 21 body joints (SMPL-X joints 1..21: left_hip ... right_wrist, in
# SMPL-X order) × 3 axis-angle components (rad), each relative to its parent,
# in SMPL-X's own joint frames. Flattened row-major: [j1x j1y j1z j2x ...].
float32[63] body_pose

# θh: hand pose as 12 PCA coefficients per hand in the body model's hand basis
# (SMPL-X hands_components, flat_hand_mean), and decoded to 15 finger joints
# × 3 axis-angle components (rad) per hand, SMPL-X hand joint order.
float32[12] left_hand_pca
float32[12] right_hand_pca
float32[45] left_hand_pose
float32[45] right_hand_pose

# Optional: the 55 SMPL-X joint positions in the world frame (m), flattened
# [x0 y0 z0 x1 ...] in SMPL-X joint order. Empty when not computed.
float32[] joints

uint8 state                 # one of STATE_*
float32 phase               # locomotion phase in [0, 1): 0 at left-foot stance start; 0 outside locomotion
float32 phase_step          # ω: phase advance per frame (cycles/frame); 0 outside locomotion
