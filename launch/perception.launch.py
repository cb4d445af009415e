"""Perception maps in RViz: the demos_ros perception node plus RViz 2.

    ros2 launch demos_ros perception.launch.py cloud:=/my/points body_pose:=/my/pose
    ros2 launch demos_ros perception.launch.py rviz:=false rate_hz:=10.0

The node reads a PointCloud2 on ``cloud`` and a PoseStamped on ``body_pose`` and
publishes ``perception/bev_elevation`` (OccupancyGrid), ``perception/bev_points``
and ``perception/sap_points`` (PointCloud2).  Parameters come from
``share/demos_ros/config/ros/perception_node.yaml``; RViz loads
``share/demos_ros/config/rviz/perception.rviz`` (fixed frame ``map``: publish
the cloud and the pose in that frame, or change the fixed frame).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    share = FindPackageShare("demos_ros")
    params_file = PathJoinSubstitution([share, "config", "ros", "perception_node.yaml"])
    rviz_config = PathJoinSubstitution([share, "config", "rviz", "perception.rviz"])
    cloud = LaunchConfiguration("cloud")
    body_pose = LaunchConfiguration("body_pose")
    return LaunchDescription([
        DeclareLaunchArgument("cloud", default_value="/cloud",
                              description="PointCloud2 topic of the scene"),
        DeclareLaunchArgument("body_pose", default_value="/body_pose",
                              description="PoseStamped topic of the body root"),
        DeclareLaunchArgument("rate_hz", default_value="30.0",
                              description="map publishing rate (Hz)"),
        DeclareLaunchArgument("rviz", default_value="true",
                              description="start RViz 2 with config/rviz/perception.rviz"),
        Node(
            package="demos_ros",
            executable="perception_node",
            name="perception_node",
            output="screen",
            parameters=[params_file,
                        {"rate_hz": ParameterValue(LaunchConfiguration("rate_hz"), value_type=float)}],
            remappings=[("cloud", cloud), ("body_pose", body_pose)],
        ),
        Node(
            package="rviz2",
            executable="rviz2",
            name="rviz2",
            arguments=["-d", rviz_config],
            # The RViz config subscribes to /cloud and /body_pose; follow the remapping.
            remappings=[("/cloud", cloud), ("/body_pose", body_pose)],
            condition=IfCondition(LaunchConfiguration("rviz")),
        ),
    ])
