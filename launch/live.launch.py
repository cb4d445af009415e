"""DEMOS on a live sensor: the synthesis node on a PointCloud2 topic, goals from RViz 2.

    ros2 launch demos_ros live.launch.py cloud:=/camera/depth/points
    ros2 launch demos_ros live.launch.py cloud:=/lidar/points rviz:=false
    ros2 launch demos_ros live.launch.py realtime_priority:=50   # the ticks at SCHED_FIFO 50 (needs rtprio)

``synthesis_node`` reads the scene cloud on ``cloud`` (any QoS), goals on
``/goal_pose`` (RViz "2D Goal Pose") and body placements on ``/initialpose``
(RViz "2D Pose Estimate"), and publishes ``body`` (BodyFrame, 30 Hz),
``motion``, ``path``, ``markers``, ``body_points`` and ``diagnostics`` in the
world frame ``map``. Its parameters come from
share/demos_ros/config/ros/synthesis_node.yaml; a cloud in another frame needs
that frame's static transform there (tf2 is not used). A scene saved to a
file can stand in for the sensor: ``ros2 run demos_ros cloud_file_node
--ros-args -p file:=scene.ply``.

RViz (config/rviz/synthesis.rviz, fixed frame ``map``) starts only where rviz2
is installed (otherwise the launch says so and runs the node alone). When a
node exits with an error (a missing weights file) the whole launch shuts down.
Every process gets ``FASTDDS_DEFAULT_PROFILES_FILE`` =
share/demos_ros/config/ros/fastdds_shm.xml unless it is set.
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
    cloud = LaunchConfiguration("cloud")
    synthesis_node = Node(
        package="demos_ros", executable="synthesis_node", name="synthesis_node", output="screen",
        parameters=[PathJoinSubstitution([share, "config", "ros", "synthesis_node.yaml"]),
                    {"use_sim_time": ParameterValue(LaunchConfiguration("use_sim_time"), value_type=bool),
                     "realtime_priority": ParameterValue(LaunchConfiguration("realtime_priority"), value_type=int)}],
        remappings=[("cloud", cloud)],
    )
    return LaunchDescription([
        DeclareLaunchArgument("cloud", default_value="/cloud", description="PointCloud2 topic of the scene"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="run the 30 Hz timer on /clock instead of the wall clock"),
        DeclareLaunchArgument("realtime_priority", default_value="0",
                              description="SCHED_FIFO priority (1-99) of the node's timer thread, so other processes "
                                          "cannot delay a tick (needs CAP_SYS_NICE or an rtprio limit); 0 = normal"),
        DeclareLaunchArgument("rviz", default_value="true",
                              description="start RViz 2 with config/rviz/synthesis.rviz "
                                          "(skipped with a message when rviz2 is not installed)"),
        set_transport_profile(),
        *with_shutdown_on_error(synthesis_node),
        # The RViz config shows /cloud; follow the remapping.
        rviz_when_installed(arguments=["-d", PathJoinSubstitution([share, "config", "rviz", "synthesis.rviz"])],
                            remappings=[("/cloud", cloud)]),
    ])
