"""The DEMOS networks (paper §3.2-3.3): GoalNet, RouteNet, PoseNet, their shared scene
encoders, inputs in the body frame, losses and checkpoints.  No ROS."""
