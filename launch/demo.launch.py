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
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="person_crossing", description="scenario preset"),
        DeclareLaunchArgument("seed", default_value="0", description="seed of the procedural scene"),
        DeclareLaunchArgument("rviz", default_value="true", description="start RViz 2"),
        Node(
            package="demos_ros", executable="scenario_node", name="scenario_node", output="screen",
            parameters=[{
                "scenario": LaunchConfiguration("scenario"),
                "seed": ParameterValue(LaunchConfiguration("seed"), value_type=int),
            }],
        ),
        Node(
            package="demos_ros", executable="perception_node", name="perception_node", output="screen",
            parameters=[PathJoinSubstitution([share, "config", "ros", "perception_node.yaml"])],
        ),
        Node(
            package="rviz2", executable="rviz2", name="rviz2",
            arguments=["-d", PathJoinSubstitution([share, "config", "rviz", "perception.rviz"])],
            condition=IfCondition(LaunchConfiguration("rviz")),
        ),
    ])
