"""Test-session setup shared by every test file.

Every ROS process started by the suite (in-process rclpy or child processes,
which inherit this environment) stays on loopback and on a domain of its own,
loads the shipped Fast DDS profile (config/ros/fastdds_shm.xml, from this
checkout: large clouds arrive as they do under the launch files and `make
demo`), and child processes import demos_ros from this checkout (the installed copy
supplies only the generated ``demos_ros.msg``, merged in by ``demos_ros/__init__.py``).
"""
import os
import random
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)  # the deprecated name of the variable below
os.environ["FASTDDS_DEFAULT_PROFILES_FILE"] = str(REPO / "config" / "ros" / "fastdds_shm.xml")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
_path = os.environ.get("PYTHONPATH", "")
if str(REPO) not in _path.split(os.pathsep):
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), _path) if p)
