# ROS parameters of demos_ros.ros.perception_node (ros2 param file format).
# Pass with: --ros-args --params-file config/ros/perception_node.yaml
# The perception settings themselves (K1, K2, S, M, C0, voxel size, ...) live in
# config/perception.yaml (section 'perception'); perception_config points elsewhere.
/**:
  ros__parameters:
    rate_hz: 30.0             # map publishing rate (Hz), 0.1..200
    perception_config: ""     # YAML with a 'perception' section; "" = shipped config/perception.yaml
    elevation_min: -1.2       # BEP elevation B (m) shown as 0 / blue  (= C0 - bep_empty_depth)
    elevation_max: 0.8        # BEP elevation B (m) shown as 100 / red (= C0, the highest B)
    sap_depth_max: 3.0        # SAP angular depth (m) coloured red; 0 m is blue
