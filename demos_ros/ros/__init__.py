"""ROS 2 edge of demos_ros: nodes and message <-> array conversions."""
