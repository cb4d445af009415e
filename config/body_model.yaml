# SMPL-X body model (demos_ros.core.body.model.BodyModelConfig)
body_model:
  # Directory laid out as <model_dir>/smplx/SMPLX_{NEUTRAL,MALE,FEMALE}.npz (or .pkl).
  # Empty: use the procedural stand-in, generated on first use into
  # $DEMOS_ROS_CACHE/body_models (default ~/.cache/demos_ros/body_models).
  model_dir: ""
  # neutral | male | female
  gender: neutral
  # shape coefficients beta (paper: 10)
  num_betas: 10
  # hand PCA components per hand (paper: theta_h in R^24 = 2 x 12)
  num_hand_pca: 12
