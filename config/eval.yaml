# Evaluation metrics (paper §4, "Evaluation Metrics"); every key is documented
# in demos_ros/core/eval/config.py (EvalConfig).
eval:
  contact_tolerance: 0.02     # m; a body touches the scene when a vertex's SDF is below this (PSI: 0)
  foot_contact_height: 0.05   # m; a foot is planted while its foot joint is this close to the surface
  floor_height: 0.0           # m; floor z where no scene distance is given
  fd_frame_stride: 10         # frames of a 60-frame window taken into the Fréchet features (6 frames)
  fd_min_std: 1.0e-6          # features with a smaller ground-truth std are only centred
  diversity_samples: 10       # samples per condition for sampling diversity
  body_chunk: 480             # bodies per body-model pass (480 x 10 475 vertices = 60 MB)
