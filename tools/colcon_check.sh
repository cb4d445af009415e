#!/usr/bin/env bash
# Builds this repository with `colcon build` in a scratch workspace, as a ROS
# user would (workspace/src/demos_ros), against the ROS 2 installation found
# in AMENT_PREFIX_PATH / CMAKE_PREFIX_PATH (default: the project's .venv), then
# checks the install space: ament index entry, share/demos_ros, the node
# executables and the generated messages importing from the install space.
# Usage: tools/colcon_check.sh [WORKSPACE_DIR]   (default: a new temp dir)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
venv="$repo/.venv"
ws="${1:-$(mktemp -d /tmp/demos_ros_colcon.XXXXXX)}"
export PATH="$venv/bin:$PATH"
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:-$venv}"
export CMAKE_PREFIX_PATH="${CMAKE_PREFIX_PATH:-$venv}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST

mkdir -p "$ws/src/demos_ros"
# the tracked and untracked-but-not-ignored files of the checkout, no .venv/build
(cd "$repo" && git ls-files -co --exclude-standard -z | xargs -0 cp --parents -t "$ws/src/demos_ros")
cd "$ws"
colcon build --base-paths src --event-handlers console_direct- \
  --cmake-args -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF >"$ws/colcon_build.log" 2>&1 \
  || { tail -40 "$ws/colcon_build.log" >&2; exit 1; }

inst="$ws/install/demos_ros"
for f in share/ament_index/resource_index/packages/demos_ros share/demos_ros/package.xml \
         share/demos_ros/launch share/demos_ros/config share/demos_ros/config/ros/fastdds_shm.xml \
         lib/demos_ros/perception_node \
         share/demos_ros/msg/BodyFrame.msg; do
  [ -e "$inst/$f" ] || { echo "colcon install space lacks $f" >&2; exit 1; }
done
# Use the install space the way `source install/setup.bash` would (colcon's
# generated hooks for PYTHONPATH, AMENT_PREFIX_PATH, LD_LIBRARY_PATH).
set +u
# shellcheck disable=SC1091
source "$ws/install/setup.bash"
set -u
cd /tmp
python - <<PY
import demos_ros, demos_ros.msg
from demos_ros.msg import BodyFrame, Motion
from ament_index_python.packages import get_package_share_directory, get_package_prefix
assert get_package_prefix("demos_ros") == "$inst", get_package_prefix("demos_ros")
assert any(p.startswith("$inst") for p in demos_ros.msg.__path__), demos_ros.msg.__path__
m = Motion(frames=[BodyFrame(state=BodyFrame.STATE_LYING)])
print("colcon build OK:", get_package_share_directory("demos_ros"), len(m.frames))
PY
