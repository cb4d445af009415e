"""Demo: a synthesised human in a synthetic dynamic scenario, with its perception maps, in RViz 2.

    ros2 launch demos_ros demo.launch.py
    ros2 launch demos_ros demo.launch.py scenario:=forklift_across seed:=3 rviz:=false

``scenario_node`` publishes ``cloud`` (scan + moving people/vehicles),
``body_pose`` (a scripted reference body) and ``goal_pose``; ``synthesis_node``
synthesises a body walking to that goal through the changing cloud (``body``,
``markers``, ``path``, ``body_points``, ``diagnostics``; parameters from
share/demos_ros/config/ros/synthesis_node.yaml) and ``perception_node`` turns
the cloud and the scripted body pose into the SAP/BEP maps (``perception/*``).
All run in the root namespace so config/rviz/synthesis.rviz finds the topics
(fixed frame ``map``); goals set in RViz ("2D Goal Pose") replace the
scenario's.
Scenarios: person_crossing, two_people_towards, forklift_across,
doorway_blocked, goal_moved, street_traffic. The headless equivalent, which
also records a bag, is ``tools/demo.py`` (``make demo``).

RViz starts only where rviz2 is installed (otherwise the launch says so and
runs the nodes alone). When any node exits with an error (e.g. an unknown
``scenario:=``), the whole launch shuts down. Every process gets
``FASTDDS_DEFAULT_PROFILES_FILE`` = share/demos_ros/config/ros/fastdds_shm.xml
(unless it is already set), so the ≈1.7 MB scene clouds arrive at full rate.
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
    scenario_node = Node(
        package="demos_ros", executable="scenario_node", name="scenario_node", output="screen",
        parameters=[{
            "scenario": LaunchConfiguration("scenario"),
            "seed": ParameterValue(LaunchConfiguration("seed"), value_type=int),
        }],
    )
    synthesis_node = Node(
        package="demos_ros", executable="synthesis_node", name="synthesis_node", output="screen",
        parameters=[PathJoinSubstitution([share, "config", "ros", "synthesis_node.yaml"])],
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
        set_transport_profile(),
        *with_shutdown_on_error(scenario_node),
        *with_shutdown_on_error(synthesis_node),
        *with_shutdown_on_error(perception_node),
        rviz_when_installed(arguments=["-d", PathJoinSubstitution([share, "config", "rviz", "synthesis.rviz"])]),
    ])
