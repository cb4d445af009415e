# Projection-based local scene perception (paper §3.2); every key is
# documented in demos_ros/core/perception/config.py (PerceptionConfig).
perception:
  # Spherical Angular Perception (SAP)
  K1: 2500              # nearest points used for SAP (paper: 2500)
  L1: 36                # longitude bins from the heading, 10 deg (paper: 36)
  L2: 18                # latitude bins -90..+90 deg, 10 deg (paper: 18)
  sap_empty_depth: 5.0  # m, value of SAP bins without a point (mask says which)
  # BEV Elevation Perception (BEP)
  K2: 20000             # nearest points used for BEP (paper: 20000)
  S: 8.2                # m, side of the body-centred square (paper: 8.2)
  M: 41                 # bins per side, 0.2 m (paper: 41)
  C0: 0.8               # elevation B = C0 - D (paper: 0.8)
  heading_aligned_bev: true   # BEV turns with the body (false: world x/y)
  bev_camera_offset: 0.0      # m, camera plane above the root
  bev_clearance: 0.9          # m above the camera plane: higher points ignored, lower ones D = 0
  bep_empty_depth: 2.0        # m, D of empty BEV bins (elevation C0 - 2.0)
  # density and index (once per cloud)
  voxel_size: 0.1             # m voxel down-sampling; 0 disables (see config.py for why 0.1)
  voxel_dense_max_cells: 268435456   # above this many voxel cells a sort replaces the bit grid (2**28 cells: 32 MB)
  index_cell_size: null       # m, k-nearest grid cell; null = automatic
  max_coordinate: 100000.0    # m, clouds with a coordinate beyond +-this are rejected (byte order / offset errors)
