# Synthetic world (demos_ros.core.world): procedural scenes, scans, SDF grids,
# walkable floor grid, A* planner, moving obstacles.  Metres, seconds, radians.
# Every key is optional; omitted keys take the documented dataclass defaults
# (demos_ros/core/world/config.py).
world:
  room:
    width: [5.0, 9.0]            # interior x extent range
    depth: [4.5, 8.0]            # interior y extent range
    height: [2.5, 3.0]           # floor to ceiling
    ceiling_probability: 0.5
    doors: [1, 2]
    door_width: [0.9, 1.1]
    tables: [0, 2]
    chairs: [1, 4]
    sofas: [0, 1]
    beds: [0, 1]
    shelves: [0, 2]
    columns: [0, 1]
    platform_probability: 0.3    # raised platform (0.26-0.36 m) with one step
  street:
    length: [24.0, 36.0]
    road_width: [6.0, 7.5]
    sidewalk_width: [2.0, 3.5]
    kerb_height: 0.15
    parked_car_probability: 0.5
  grid:
    resolution: 0.1              # walkable floor grid cell
    body_radius: 0.25            # obstacle inflation for planning
    step_max: 0.2                # walkable height change between cells
    head_clearance: 2.0
  planner:
    spacing: 0.1                 # returned polyline point spacing
    smoothing_iterations: 2
    snap_radius: 0.4
    turn_radius: 0.6             # m, corners rounded by collision-free arcs of up to this radius
  scan:
    density: 400.0               # points per m^2
    noise: 0.005                 # gaussian sensor noise std
    occlusion: false             # true: only surfaces seen from the scene's sensor
  sdf:
    dim: 128                     # cubic grid, PROX layout (PROX ships 256)
    margin: 0.3
    max_height: 3.2
  dynamic:
    rate: 30.0                   # cloud stream frames per second
    density: 400.0               # points per m^2 on moving obstacles
    person_speed: 1.2
    forklift_speed: 2.0
    car_speed: 5.0
