# A sequence of SMPL-X body frames of one body at a fixed rate: the latent
# motion buffer S̈_T or a hypothesised motion Ŝ_T (paper §3.1, §3.4), with the
# goal it aims at. All frames share header.frame_id (REP-103 world frame, see
# BodyFrame.msg for the body-frame convention).

uint8 KIND_LATENT = 0       # latent motion S̈_T: frames[0] is the execution frame
uint8 KIND_HYPOTHESIS = 1   # hypothesised motion Ŝ_T predicted at time T (frames T+1..T+k)
uint8 KIND_RECORDED = 2     # ground truth or recorded motion (datasets, bags)

std_msgs/Header header      # stamp: time of frames[0]; frame_id: world frame
string body_id              # id of the body these frames belong to
uint8 kind                  # one of KIND_*
float32 frame_rate          # frames per second (30 in DEMOS); frame i is at header.stamp + i / frame_rate
BodyFrame[] frames          # k frames (k = 60, 2 s, in DEMOS), oldest first

# Goal the motion aims at (t_G, r_G) in the world frame: position (m) of the
# pelvis joint at the goal and the body's orientation there (body convention).
geometry_msgs/Pose goal
uint8 goal_state            # BodyFrame.STATE_* the body should be in at the goal
