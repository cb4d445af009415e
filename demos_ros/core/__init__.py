"""Pure-Python core of demos_ros: perception, body model, networks, synthesis.

Nothing under this package may import rclpy or any ROS message module; the
test suite enforces it (test/test_core_without_ros.py).
"""
