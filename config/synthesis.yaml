# Online synthesis (paper §3.4): demos_ros.core.synthesis.config.SynthesisConfig.
# Every key is documented in demos_ros/core/synthesis/ (config.py LoopConfig, blending.py,
# route_correction.py, no_skating.py, elevation_graph.py, goals.py). Comments: meaning (paper value).
synthesis:
  loop:
    rate_hz: 30.0              # ticks per second, one executed frame per tick (paper 30 FPS)
    goal_tolerance: 0.3        # ε, m, horizontal distance at which a goal counts as reached (not given)
    on_goal: stop              # stop: stay (idle) at the goal; next: GoalNet samples the next goal
    sample_goals: true         # bodies without a goal get one from GoalNet and the elevation filter F
    goal_state_from_map: true  # a sampled goal on a seat cell is a sit, on a bed cell a lie
    replan_every: 15           # ticks between A* re-plans (also on every new cloud and new goal)
    crop_voxel: 0.05           # m, voxel of the point crop (= dataset.cloud_voxel the networks trained on)
    max_step: 0.5              # m, a larger pelvis jump in one tick is divergence: the body holds its last frame
    net_fast_path: true        # RouteNet + PoseNet traced and frozen per batch size (same outputs, faster)
    flush_denormal: true       # torch.set_flush_denormal(True): subnormal floats slow the CPU kernels
    retry_refused: true        # a refused user goal is checked again at every re-plan (new cloud) until accepted
    hypothesis_every: 20       # demos: ticks per new hypothesis (paper 1); in between the buffer runs frame by frame.
                               # Every tick, the pre-Step-9 networks' lagging first frames (slow, small strides) dominated
                               # the executed frame and the gait died out (0.27 m/s, 0/4 static goals); 20: 0.70 m/s, 2/4
    max_speed: 1.0             # m/s, RouteNet's route is slowed to this mean speed before PoseNet reads it (beyond the
                               # paper; null: off); routes at 1.2-1.6 m/s, which few training windows have, drew
                               # swing-foot jumps of 23-47 cm per frame from PoseNet (route_length.py)
    route_to_goal: true        # RouteNet's route never runs past a floor goal: walking to it, no longer than the
                               # distance + goal_tolerance; reached, than the distance (beyond the paper; without it
                               # 8 of 11 bodies ended 0.5-1.2 m from the goal they had reached; route_length.py)
    max_joint_step: 0.18       # m, a joint stepping farther between two output frames moves the pose back towards the
                               # previous one (beyond the paper; null: off; a swing foot peaks at 13-17 cm per frame
                               # at 1.4-1.6 m/s); the stance-foot corrections after it may add a few cm (joint_speed.py)
    scene_ticks: 3             # ticks over which update_scene prepares a new cloud on the tick thread (1: at once);
                               # 3 = a 10 Hz cloud at 30 Hz ticks, in use at the third tick (bench/tick.py)
    scene_around_hypotheses: true  # a tick expected to hypothesise carries no slice of the staged cloud (the others
                               # take its share; in use by the third tick): a hypothesis tick 12 ms, not 16 (bench/tick.py)
    prefetch_inputs: true      # the next hypothesis' inputs (perception) computed at the end of the tick before, used
                               # when scene, bodies and goals are unchanged: the same motion, a smaller hypothesis tick
  blend:
    nu: 4.0                    # ν of the time-variant blending weight α^ν (paper 4)
  route:
    cutoff_hz: 0.5             # low-pass l: velocity-spectrum bins <= this come from the A* path (not given)
    m: 15                      # frame of the angle between T̈ and T̄ for M_rot (paper 15)
    min_displacement: 0.05     # m over frames 0..m below which a body counts as standing (not given)
    min_path_length: 0.05      # m, shorter A* paths correct nothing (not given)
    max_turn: 0.05             # rad, largest M_rot per tick (beyond the paper, null: no limit); M_rot turns the
                               # execution frame too, unlimited it yawed bodies 30-45° per frame back and forth
  no_skating:
    kappa: 0.6                 # κ, share of the anchored part's drift taken back (paper 0.6)
    vertical: true             # also take back the vertical drift (a stance foot neither sinks nor floats)
    planted_margin: 0.03       # m, beyond the paper: a foot is anchored only while on the perceived floor
    stance_from: phase         # a walker's anchored foot: phase (paper) or height (the lower foot, beyond the paper)
    max_drift: 0.08            # m, beyond the paper: an anchored part that moved farther in one tick is not held
                               # (a foot the phase called planted moved 14 cm in a tick; held, it threw the body 8.5 cm)
  grounding:                   # beyond the paper: stance feet grounded on the perceived floor
    enabled: true
    kappa: 0.6                 # share of the gap to the floor closed per tick
    max_gap: 0.25              # m, a larger gap to the surface under the stance feet is not their floor (table, seat)
    upright_kappa: 0.3         # share of a walking body's root tilt taken out per tick (0: off); without it the
                               # forward lean grows to 30-50° in 12 s and RouteNet's routes shrink with it
  foot_lock:                   # beyond the paper: a planted foot stays put, the leg re-posed by two-bone IK
    enabled: true
    height_margin: 0.015       # m, a ball (foot joint) within this of its standing height over the floor may lock
    engage_step: 0.025         # m, ... when the networks' ball moved at most this since the last tick
    release_distance: 0.12     # m, the networks' ball this far from the lock point lets it go
    chase_step: 0.08           # m, the most a let-go ball moves per frame on its way back to the networks' ball
    step_height: 0.05          # m, the most it is lifted on that way (stepped, not dragged)
    max_below: 0.25            # m, a ball farther below the surface under it is not over its floor (a shelf top)
  graph:
    cell: 0.2                  # m, elevation-graph cell (= perception S / M, the paper's BEV bin)
    half_size: 12.0            # m, largest window half side around the body (clipped to the scan's extent)
    max_height: 1.9            # m above the floor; higher points (ceilings, lamps, lintels) are walked under
    step: 0.12                 # m, floor tolerance and largest height step inside a flat region
    kerb: 0.2                  # m, largest step between two flat floor regions (a kerb: people step up ~0.2 m)
    kerb_min_area: 1.0         # m², smallest flat region off the body's level that is floor (a road, a pavement)
    seat_height: [0.3, 0.6]    # m above the floor, seat surfaces (paper: idle -> sit at 0.3-0.6 m)
    bed_height: [0.3, 0.7]     # m above the floor, lying surfaces (not given; tables at 0.72+ stay obstacles)
    bed_size: [1.6, 0.8]       # m, smallest (length, width) of a bed region (not given)
    body_radius: 0.25          # m, free radius around a walkable cell centre (half shoulder width 0.23 x stature / 2
                               # = 0.2 m for 1.75 m, MOTION_FACTS; = world.grid.body_radius the scenario paths use)
    unknown_blocks: true       # unscanned cells inside the window block like obstacles
    top_band: 0.03             # m, points this close below a cell's top form its surface
    min_coverage: 0.5          # share of a cell its top surface must cover to be a sit/lie goal
    fill_min_known: 6          # a one-cell hole with this many known neighbours on one surface is filled
    reach: 0.6                 # m, farthest walkable cell from which a body steps onto a seat
    bed_reach: 1.0             # m, the same for a bed
    snap_radius: 1.2           # m, a start off walkable floor snaps to the nearest walkable cell within
    goal_snap_radius: 0.3      # m, a goal next to an obstacle snaps within this, else it is refused
  goal:
    sigma_t: 2.0               # σ_t, m, of N(t̂_g, σ_t² I) the goal is drawn from (paper 2)
    standing_pelvis: 0.92      # m above the floor (procedural generator's median)
    height_scale: 1.0          # body height / the procedural bodies' height
    sitting_pelvis: 0.14       # m above the seat top (procedural median)
    lying_pelvis: 0.12         # m above the mattress top (procedural median)
    sit_on_beds: true          # sitting goals may also be bed edges no higher than a seat
    approach_distance: 3.0     # m, beyond the paper: a floor goal nearer than this is shown to the networks this
                               # far ahead on the line to it (the goal check uses the goal itself; 0: off). The
                               # pre-Step-9 RouteNet ended its routes 0.6-0.7 m short, barely moving within ~0.9 m:
                               # static rooms 0-7, 15 s: 0 -> 2/8 goals reached, 3.0 -> 8/8 (goals.py docstring)
