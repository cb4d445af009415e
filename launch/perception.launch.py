"""Perception maps in RViz: the demos_ros perception node plus RViz 2.

    ros2 launch demos_ros perception.launch.py cloud:=/my/points body_pose:=/my/pose
    ros2 launch demos_ros perception.launch.py rviz:=false rate_hz:=10.0

The node reads a PointCloud2 on ``cloud`` and a PoseStamped on ``body_pose`` and
publishes ``perception/bev_elevation`` (OccupancyGrid), ``perception/bev_points``
and ``perception/sap_points`` (PointCloud2).  Parameters come from
``share/demos_ros/config/ros/perception_node.yaml``; RViz loads
``share/demos_ros/config/rviz/perception.rviz`` (fixed frame ``map``: publish
the cloud and the pose in that frame, or change the fixed frame).

RViz starts only where rviz2 is installed (otherwise the launch says so and
runs the node alone); when a process exits with an error the launch shuts
down.  The processes get ``FASTDDS_DEFAULT_PROFILES_FILE`` =
share/demos_ros/config/ros/fastdds_shm.xml unless it is set.  Clouds larger
than about 0.5 MB arrive only when the process that PUBLISHES them loads that
profile too (README, "Large clouds").
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from demos_ros.ros.launch_actions import rviz_when_installed, set_transport_profile, with_shutdown_on_error


def generate_launch_description():
    share = FindPackageShare("demos_ros")
    params_file = PathJoinSubstitution([share, "config", "ros", "perception_node.yaml"])
    rviz_config = PathJoinSubstitution([share, "config", "rviz", "perception.rviz"])
    cloud = LaunchConfiguration("cloud")
    body_pose = LaunchConfiguration("body_pose")
    perception_node = Node(
        package="demos_ros",
        executable="perception_node",
        name="perception_node",
        output="screen",
        parameters=[params_file,
                    {"rate_hz": ParameterValue(LaunchConfiguration("rate_hz"), value_type=float)}],
        remappings=[("cloud", cloud), ("body_pose", body_pose)],
    )
    return LaunchDescription([
        DeclareLaunchArgument("cloud", default_value="/cloud",
                              description="PointCloud2 topic of the scene"),
        DeclareLaunchArgument("body_pose", default_value="/body_pose",
                              description="PoseStamped topic of the body root"),
        DeclareLaunchArgument("rate_hz", default_value="30.0",
                              description="map publishing rate (Hz)"),
        DeclareLaunchArgument("rviz", default_value="true",
                              description="start RViz 2 with config/rviz/perception.rviz "
                                          "(skipped with a message when rviz2 is not installed)"),
        set_transport_profile(),
        *with_shutdown_on_error(perception_node),
        # The RViz config subscribes to /cloud and /body_pose; follow the remapping.
        rviz_when_installed(arguments=["-d", rviz_config], remappings=[("/cloud", cloud), ("/body_pose", body_pose)]),
    ])
