"""Demo: a synthetic dynamic scenario streamed into the perception node, shown in RViz 2.

    ros2 launch demos_ros demo.launch.py
    ros2 launch demos_ros demo.launch.py scenario:=forklift_across seed:=3 rviz:=false

``scenario_node`` publishes ``cloud`` (scan + moving people/vehicles),
``body_pose`` (a scripted reference body) and ``goal_pose``; ``perception_node``
turns them into the SAP/BEP maps (``perception/*``). Both run in the root
namespace so config/rviz/perception.rviz finds the topics (fixed frame ``map``).
Scenarios: person_crossing, two_people_towards, forklift_across,
doorway_blocked, goal_moved, street_traffic. The headless equivalent, which
also records a bag, is ``tools/demo.py`` (``make demo``).

RViz starts only where rviz2 is installed (otherwise the launch says so and
runs the nodes alone). When any node exits with an error (e.g. an unknown
``scenario:=``), the whole launch shuts down. Every process gets
``FASTDDS_DEFAULT_PROFILES_FILE`` = share/demos_ros/config/ros/fastdds_shm.xml
(unless it is already set), so the 1-2 MB scene clouds arrive at full rate.
"""
from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, LogInfo, OpaqueFunction, RegisterEventHandler,
                            SetEnvironmentVariable, Shutdown)
from launch.event_handlers import OnProcessExit
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PROFILE_VAR = "FASTDDS_DEFAULT_PROFILES_FILE"


def rviz_installed() -> bool:
    """Whether the ament index knows rviz2."""
    try:
        get_package_prefix("rviz2")
    except PackageNotFoundError:
        return False
    return True


def shutdown_on_error(event, context):
    """OnProcessExit handler: a process that exits with an error shuts the whole launch down."""
    if event.returncode != 0:
        return [Shutdown(reason=f"{event.process_name} exited with status {event.returncode}")]
    return None


def with_shutdown_on_error(node):
    """``node`` and the handler that ends the launch when it fails."""
    return [node, RegisterEventHandler(OnProcessExit(target_action=node, on_exit=shutdown_on_error))]


def rviz(context):
    """RViz 2 with config/rviz/perception.rviz when rviz:=true and rviz2 is installed."""
    if LaunchConfiguration("rviz").perform(context).lower() not in ("true", "1"):
        return []
    if not rviz_installed():
        return [LogInfo(msg="rviz2 is not installed: running without RViz "
                            "(install rviz2 for your ROS distribution, or pass rviz:=false)")]
    share = FindPackageShare("demos_ros")
    return with_shutdown_on_error(Node(
        package="rviz2", executable="rviz2", name="rviz2",
        arguments=["-d", PathJoinSubstitution([share, "config", "rviz", "perception.rviz"])],
    ))


def generate_launch_description():
    share = FindPackageShare("demos_ros")
    profile = PathJoinSubstitution([share, "config", "ros", "fastdds_shm.xml"])
    scenario_node = Node(
        package="demos_ros", executable="scenario_node", name="scenario_node", output="screen",
        parameters=[{
            "scenario": LaunchConfiguration("scenario"),
            "seed": ParameterValue(LaunchConfiguration("seed"), value_type=int),
        }],
    )
    perception_node = Node(
        package="demos_ros", executable="perception_node", name="perception_node", output="screen",
        parameters=[PathJoinSubstitution([share, "config", "ros", "perception_node.yaml"])],
    )
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="person_crossing", description="scenario preset"),
        DeclareLaunchArgument("seed", default_value="0", description="seed of the procedural scene"),
        DeclareLaunchArgument("rviz", default_value="true",
                              description="start RViz 2 (skipped with a message when rviz2 is not installed)"),
        SetEnvironmentVariable(PROFILE_VAR, EnvironmentVariable(PROFILE_VAR, default_value=profile)),
        *with_shutdown_on_error(scenario_node),
        *with_shutdown_on_error(perception_node),
        OpaqueFunction(function=rviz),
    ])
