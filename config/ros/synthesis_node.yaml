# ROS parameters of demos_ros.ros.synthesis_node (ros2 param file format).
# Pass with: --ros-args --params-file config/ros/synthesis_node.yaml
# The synthesis settings themselves (loop, blending, route correction, graph, goals) live in
# config/synthesis.yaml (section 'synthesis'), perception in config/perception.yaml;
# synthesis_config points elsewhere.  Read-only parameters are read at start-up.
/**:
  ros__parameters:
    world_frame: "map"          # frame of every output; read-only
    rate_hz: 30.0               # tick rate (Hz), 1..120; one 1/30 s frame per tick (paper: 30 FPS)
    bodies: ["demos_0"]         # body ids (one batched synthesiser); several: <id>/goal_pose, <id>/initialpose, <id>/path; read-only
    start: [0.0, 0.0, 0.0]      # x, y, yaw (m, m, rad) on reset: 3 numbers, or 3 per body
    body_spacing: 1.0           # m between bodies sharing one start triple (lined up to its left), 0..20
    method: "demos"             # demos | concat | iterative (the paper's baselines); read-only
    weights_dir: ""             # networks directory; "" = the shipped weights; read-only
    synthesis_config: ""        # YAML with 'synthesis' and 'perception'; "" = shipped config/*.yaml; read-only
    seed: 0                     # seed of z^g, z^p and goal sampling; read-only
    torch_threads: 1            # torch CPU threads; read-only
    motion_rate_hz: 2.0         # 'motion' (latent buffer S̈_T, 60 frames) rate, 0 = off, 0..30
    path_rate_hz: 10.0          # 'path' (planned route) rate, 0 = off, 0..30
    mesh_rate_hz: 2.0           # mesh TRIANGLE_LIST marker rate per body (the bodies in turn), 0 = off, 0..30
    mesh_triangles: 1000        # about this many triangles in the mesh marker, 50..21000; read-only
    body_points_rate_hz: 5.0    # 'body_points' (body surface cloud) rate, 0 = off, 0..30
    body_points_count: 800      # surface points per body, 10..10475; read-only
    diagnostics_rate_hz: 1.0    # 'diagnostics' rate, 0.1..10
    cloud_timeout_s: 2.0        # a cloud older than this (s) is reported stale (still used)
    max_cloud_points: 1000000   # larger clouds are thinned by a stride before they are prepared
    ingest_nice: 5              # niceness added to the cloud preparation (Linux): the ticks win; read-only
    ingest_process: true        # prepare clouds in a child process (off the node's GIL and core); false: a thread; read-only
    realtime_priority: 0        # SCHED_FIFO priority (1-99) of the timer thread (needs CAP_SYS_NICE or rtprio); 0 = normal; read-only
    # Static transforms of source frames (no tf2 here; see demos_ros/ros/frames.py), one per
    # frame: the pose of the frame in world_frame, [x, y, z, qx, qy, qz, qw] (the numbers of
    # tf2_ros static_transform_publisher). E.g. a y-down, z-forward camera 1.2 m up looking along +x:
    # transform:
    #   camera_optical: [0.0, 0.0, 1.2, -0.5, 0.5, -0.5, 0.5]
