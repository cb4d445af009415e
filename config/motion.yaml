# Procedural scene-aware human motion (demos_ros.core.procedural); every key is
# documented in demos_ros/core/procedural/config.py (MotionConfig).  Metres,
# seconds, degrees where the name says _deg.  Motions are
# demos_ros.core.constants.FPS (30) frames per second.
motion:
  speed_range: [0.5, 1.6]      # m/s, walking speed sampled per walk
  cadence_at_rest: 60.0        # steps/min, intercept of cadence = a + b * v
  cadence_per_speed: 38.5      # steps/min per m/s (110 steps/min at 1.3 m/s)
  reference_leg_length: 0.79   # m, hip-ankle legs the cadence law is for; other legs scale step length (dynamic similarity)
  step_width: 0.16             # m, lateral distance between the two ankles while walking
  double_support: 0.10         # share of the gait cycle at each end of stance
  accel_steps: 2               # steps to reach (and to leave) the steady speed
  knee_swing_peak_deg: 52.0    # peak knee flexion in early swing
  swing_peak_at: 0.26          # where in the swing the knee peaks (0..1)
  toe_off_pitch_deg: 68.0      # heel-up angle of the foot at toe-off (60-90)
  heel_strike_pitch_deg: 25.0  # toe-up angle of the foot at heel strike (20-35)
  foot_clearance: 0.015        # m, minimal toe/heel clearance in swing
  pelvis_sway: 0.02            # m, lateral pelvis amplitude at 1.3 m/s
  pelvis_rotation_deg: 4.0     # axial pelvis rotation amplitude
  pelvis_obliquity_deg: 3.0    # pelvic list amplitude
  knee_stand_deg: 6.0          # knee flexion when standing (legs never lock)
  arm_swing_deg: 17.0          # shoulder flexion amplitude at 1.3 m/s
  elbow_flexion_deg: 25.0      # mean elbow flexion while walking
  yaw_smoothing: 0.35          # s, gaussian time constant of the body yaw following the path
  # upper body while walking, turning on the spot, planned-path heading
  arm_swing_floor: 0.3         # share of arm_swing_deg kept when slow (full at 1.3 m/s)
  elbow_swing_deg: 10.0        # elbow flexion amplitude with the arm swing (range 2x)
  thorax_rotation_deg: 6.0     # shoulder-line counter-rotation amplitude at 1.3 m/s
  turn_step_deg: 50.0          # largest body turn per step when turning on the spot
  turn_step_duration: 0.42     # s, one turning step on the spot
  turn_on_spot_deg: 25.0       # start/end yaw off the path tangent by more than this: turn on the spot
  turn_end_back: 0.15          # m, a walk ending in such a turn stops this short and steps back while turning
  path_smoothing: 0.3          # m, gaussian smoothing of the walked path along its length (no kinks)
  idle_duration: [1.0, 2.5]    # s, standing still between activities
  sit_duration: [1.8, 2.2]     # s, stand-to-sit
  sit_idle_duration: [2.0, 4.0]   # s, sitting still
  trunk_flexion_deg: 38.0      # peak trunk flexion while sitting down
  # sit-to-stand (its own motion: feet back, lean forward over the feet, rise)
  stand_up_duration: [1.6, 2.2]   # s, lean start to standing (1.5-2.5)
  stand_up_seat_off: 0.4       # share of stand_up_duration at which the pelvis starts to rise
  stand_up_lean_deg: [34.0, 42.0] # peak pelvis -> neck lean, just after seat-off (30-45)
  stand_up_pelvis_ahead: 0.04  # m, pelvis in front of the rearmost heel at seat-off
  stand_up_heel_gap: 0.02      # m, drawn-back heels in front of the seat's front edge
  feet_back_duration: 0.6      # s, drawing the feet back one after the other
  lie_duration: [3.5, 4.5]     # s, sit-to-lie and lie-to-sit
  lie_idle_duration: [3.0, 6.0]   # s, lying still
  betas_std: 1.0               # betas ~ N(0, std^2) clipped to +-betas_clip
  betas_clip: 2.0
  max_penetration: 0.015       # m, the generator lifts a body out of furniture deeper than this
  max_joint_step: 0.149        # m/frame, planned peak of the swinging foot joint (~2.7x the walking speed; the Step 4 bound is 0.15)
  # ---- gait shape and walker variability (bench/gait.py) ----
  knee_heel_strike_deg: 5.0    # stance knee at heel strike; the stance leg sets the pelvis height
  knee_loading_deg: 16.0       # loading-response peak of the stance knee ...
  knee_loading_at: 0.11        # ... at this share of the gait cycle
  knee_midstance_deg: 4.0      # stance knee at mid-stance
  knee_preswing_deg: 25.0      # the trailing knee bent at least this much at toe-off (no re-extension)
  pelvis_sway_exponent: 0.7    # sway x (1.3 m/s / v) ** this
  style_stride_scale: [0.94, 1.06]        # per motion: step length and duration x this, same speed
  style_arm_swing_scale: [0.85, 1.15]     # per motion: x shoulder swing
  style_sway_scale: [0.75, 1.25]          # per motion: x pelvis sway
  style_step_time_asymmetry: [0.0, 0.02]  # per motion: |left/right step-time asymmetry|
  style_knee_peak_asymmetry_deg: [0.0, 1.5]   # per motion: |left/right swing knee peak difference| / 2
  style_step_time_noise: [0.035, 0.05]    # per motion: CV of step durations (stride CV ≈ this / sqrt 2)
