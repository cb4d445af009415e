"""demos_ros: DEMOS motion synthesis (Spherical-BEV perception) as a ROS 2 package.

``demos_ros.core`` is the pure-Python core (no rclpy, no ROS message modules);
``demos_ros.ros`` is the ROS 2 edge; ``demos_ros.msg`` holds the generated
message types (built from ``msg/*.msg`` by rosidl at install time).
"""
import pkgutil

# The generated ``demos_ros.msg`` lives in the installed copy of this package
# (site-packages); a source checkout on sys.path first would hide it.  Merging
# both directories into one package path makes ``demos_ros.msg`` importable
# from a checkout as well as from an installed tree.
__path__ = pkgutil.extend_path(__path__, __name__)

__version__ = "0.1.0"
