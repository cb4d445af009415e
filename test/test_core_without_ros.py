"""The core must be usable without ROS: scripts, notebooks and training import it."""
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# A child interpreter where importing rclpy or any ROS interface module fails,
# importing every module under demos_ros.core.
_PROBE = r"""
import importlib, importlib.abc, pkgutil, sys

BLOCKED_PREFIXES = ("rclpy", "rosidl_", "rpyutils", "ament_index_python", "demos_ros.msg", "demos_ros.ros")
ROS_INTERFACE_SUFFIX = (".msg", ".srv", ".action")

class NoRos(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        top = name.split(".")[0]
        if name.startswith(BLOCKED_PREFIXES) or top.endswith(("_msgs", "_srvs", "_interfaces")) \
                or (name.endswith(ROS_INTERFACE_SUFFIX) and top != "demos_ros"):
            raise ImportError(f"ROS module {name!r} imported by the core")
        return None

sys.meta_path.insert(0, NoRos())
import demos_ros.core as core
# every module except __main__ entry points (importing one runs its command line)
names = [m.name for m in pkgutil.walk_packages(core.__path__, "demos_ros.core.") if not m.name.endswith(".__main__")]
for name in names:
    importlib.import_module(name)
leaked = sorted(m for m in sys.modules if m.startswith(("rclpy", "rosidl", "demos_ros.msg", "demos_ros.ros")))
assert not leaked, leaked
print(len(names))
"""


def test_whole_core_imports_when_ros_cannot_be_imported():
    env = dict(os.environ)
    result = subprocess.run(
        [sys.executable, "-c", _PROBE], cwd=REPO, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    n_modules = int(result.stdout.strip().splitlines()[-1])
    assert n_modules >= 3  # config, frames, rotations at least; grows with the core


def test_probe_really_blocks_rclpy():
    """The guard itself works: a module that imports rclpy fails under it."""
    probe = _PROBE.split("import demos_ros.core as core")[0] + "import rclpy\n"
    result = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "ROS module 'rclpy' imported by the core" in result.stderr
