"""Launch actions shared by the launch files in launch/ (needs `launch` and `launch_ros`).

* :func:`set_transport_profile` — ``FASTDDS_DEFAULT_PROFILES_FILE`` for every
  process started after it: the shipped config/ros/fastdds_shm.xml (large
  clouds through shared memory), unless the variable is already set.
* :func:`with_shutdown_on_error` — a node plus the handler that shuts the whole
  launch down when its process exits with a non-zero status.
* :func:`rviz_when_installed` — RViz 2 when the ``rviz`` launch argument is
  true and rviz2 is installed; otherwise a log line and the nodes run alone.

Only the launch files import this module; nothing else in demos_ros needs
`launch`.
"""
from __future__ import annotations

from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from launch.actions import LogInfo, OpaqueFunction, RegisterEventHandler, SetEnvironmentVariable, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "demos_ros"
TRANSPORT_PROFILE_VAR = "FASTDDS_DEFAULT_PROFILES_FILE"
TRANSPORT_PROFILE = ("config", "ros", "fastdds_shm.xml")  # below share/demos_ros


def set_transport_profile() -> SetEnvironmentVariable:
    """Point Fast DDS at the shipped profile (keeping a profile the user has exported)."""
    shipped = PathJoinSubstitution([FindPackageShare(PACKAGE), *TRANSPORT_PROFILE])
    return SetEnvironmentVariable(TRANSPORT_PROFILE_VAR,
                                  EnvironmentVariable(TRANSPORT_PROFILE_VAR, default_value=shipped))


def shutdown_on_error(event, context):
    """OnProcessExit handler: a process that exits with an error shuts the whole launch down."""
    if event.returncode != 0:
        return [Shutdown(reason=f"{event.process_name} exited with status {event.returncode}")]
    return None


def with_shutdown_on_error(node: Node) -> list:
    """``node`` and the handler that ends the launch when it fails."""
    return [node, RegisterEventHandler(OnProcessExit(target_action=node, on_exit=shutdown_on_error))]


def rviz_installed() -> bool:
    """Whether the ament index knows rviz2."""
    try:
        get_package_prefix("rviz2")
    except PackageNotFoundError:
        return False
    return True


def rviz_when_installed(**node_kwargs) -> OpaqueFunction:
    """RViz 2 (``Node(package="rviz2", **node_kwargs)``) when rviz:=true and rviz2 is installed.

    The launch file declares the ``rviz`` argument. RViz, too, ends the launch
    when it exits with an error.
    """
    def start(context):
        if LaunchConfiguration("rviz").perform(context).lower() not in ("true", "1"):
            return []
        if not rviz_installed():
            return [LogInfo(msg="rviz2 is not installed: running without RViz "
                                "(install rviz2 for your ROS distribution, or pass rviz:=false)")]
        return with_shutdown_on_error(Node(package="rviz2", executable="rviz2", name="rviz2", **node_kwargs))

    return OpaqueFunction(function=start)
