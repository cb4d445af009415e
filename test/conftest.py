"""Test-session setup shared by every test file.

Every ROS process started by the suite (in-process rclpy or child processes,
which inherit this environment) stays on loopback and on a domain of its own.
"""
import os
import random

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
os.environ.setdefault("OMP_NUM_THREADS", "1")
