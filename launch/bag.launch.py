"""DEMOS on a recorded bag: the bag player feeds the synthesis node on simulated time.

    ros2 launch demos_ros bag.launch.py bag:=/data/run1
    ros2 launch demos_ros bag.launch.py bag:=/data/run1 rate:=0.5 loop:=true topics:="['/cloud', '/goal_pose']"

``bag_player`` (rosbags; ``ros2 bag play --clock`` does the same where
rosbag2 is installed) publishes the bag's ``topics`` (default ``/cloud`` only:
a bag recorded from an earlier synthesis run also holds ``/body``,
``/markers``, ... which the new run publishes itself) with their recorded
timing and ``/clock``; ``synthesis_node`` runs with ``use_sim_time`` true, so
its 30 Hz timer follows the bag's clock (``rate`` slows it down or speeds it
up). Playback starts after ``delay`` seconds, once the node has loaded its
networks and subscribed. Goals come from RViz (``/goal_pose``) or from the
bag when it recorded them and ``topics`` names them.

When the bag ends the player exits with status 0 (the node keeps the last
cloud and its clock stops); with ``loop:=true`` it starts again. A player or
node that exits with an error (a missing bag) shuts the launch down. RViz
(config/rviz/synthesis.rviz) starts only where rviz2 is installed.
"""
from typing import List

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from demos_ros.ros.launch_actions import rviz_when_installed, set_transport_profile, with_shutdown_on_error


def generate_launch_description():
    share = FindPackageShare("demos_ros")
    synthesis_node = Node(
        package="demos_ros", executable="synthesis_node", name="synthesis_node", output="screen",
        parameters=[PathJoinSubstitution([share, "config", "ros", "synthesis_node.yaml"]), {"use_sim_time": True}],
    )
    bag_player = Node(
        package="demos_ros", executable="bag_player", name="bag_player", output="screen",
        parameters=[{
            "bag": LaunchConfiguration("bag"),
            "rate": ParameterValue(LaunchConfiguration("rate"), value_type=float),
            "start_offset": ParameterValue(LaunchConfiguration("start_offset"), value_type=float),
            "loop": ParameterValue(LaunchConfiguration("loop"), value_type=bool),
            "topics": ParameterValue(LaunchConfiguration("topics"), value_type=List[str]),
            "delay": ParameterValue(LaunchConfiguration("delay"), value_type=float),
            "clock": True,
        }],
    )
    return LaunchDescription([
        DeclareLaunchArgument("bag", description="rosbag2 directory (MCAP or sqlite3) to play"),
        DeclareLaunchArgument("rate", default_value="1.0", description="playback speed factor"),
        DeclareLaunchArgument("start_offset", default_value="0.0", description="seconds into the bag to start from"),
        DeclareLaunchArgument("loop", default_value="false", description="play the bag again when it ends"),
        DeclareLaunchArgument("topics", default_value="['/cloud']",
                              description="recorded topics to play, a YAML list ([''] = all)"),
        DeclareLaunchArgument("delay", default_value="5.0",
                              description="seconds before playback starts (the node loads its networks)"),
        DeclareLaunchArgument("rviz", default_value="true",
                              description="start RViz 2 (skipped with a message when rviz2 is not installed)"),
        set_transport_profile(),
        *with_shutdown_on_error(synthesis_node),
        *with_shutdown_on_error(bag_player),
        rviz_when_installed(arguments=["-d", PathJoinSubstitution([share, "config", "rviz", "synthesis.rviz"])],
                            parameters=[{"use_sim_time": True}]),
    ])
