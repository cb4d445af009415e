# Anchor-based state annotation and locomotion phase (paper §3.1); every key
# is documented in demos_ros/core/states/annotation.py (AnnotationConfig).
annotation:
  # contact_distance and contact_speed are also the generator's ground-truth
  # contact thresholds (demos_ros.core.procedural, MotionGenerator.from_config)
  contact_distance: 0.05      # m, vertex-scene contact threshold (PROX/POSA-style 5 cm)
  contact_fraction: 0.1       # share of a part's vertices that must touch
  contact_speed: 0.2          # m/s, a part is still below this mean vertex speed
  speed_estimate: central     # or min_one_sided: no 1-frame stance-start delay
  speed_smoothing_frames: 3   # odd, centred running median of part speed (0.1 s)
  min_anchor_frames: 3        # anchors shorter than this are dropped
  anchor_gap_frames: 2        # drop-outs inside an anchor up to this long are filled
  locomotion_gap_frames: 8    # IDLE/INVALID runs this short inside walking -> LOCOMOTION
  lying_max_back_rise: 0.25   # m; back anchored is LYING only if its centroid rises less above the gluteus (null: paper's literal rule)
  default_step_time: 0.55     # s per step where a walk has < 2 gait events (~110 steps/min)
