# Unified sample dataset (demos_ros.core.dataset): windows, split, shards, scene
# clouds, generation.  Every key is documented in demos_ros/core/dataset/config.py.
dataset:
  # horizon: k future frames per sample, default demos_ros.core.constants.HORIZON = 60 (2 s at 30 FPS, paper §3.1/4.1)
  stride: 5                 # a starting frame every 5 frames (paper §4.1)
  test_fraction: 0.25       # scenes held out for test; the split is by scene (paper §4.1)
  split_seed: 0
  shard_frames: 50000       # frames per shard (~14 MB of arrays)
  cloud_voxel: 0.05         # m, the stored per-scene scan cloud is voxel down-sampled to this
  crop_points: 20000        # nearest scene points returned around the start (paper K2)
  scene_kinds: [room]       # drawn in turn: room, hall, street
  motion_seconds: 10.0      # length of one synthetic test motion (--motions synthetic)
  motion_program: auto      # generator program: auto (walk/sit/lie as the scene allows), walk, sit, lie
  precompute_perception: false   # true: store SAP/BEP maps per sample
  balance_lying: 0.20       # generate --balance-states: lying share of the frames to aim for (bed rooms are few)
  balance_sitting: 0.15     # generate --balance-states: sitting share of the frames to reach
  prior_checkpoint: ""      # VPoser checkpoint: also store theta_p latents ("" = axis-angle pose only)
