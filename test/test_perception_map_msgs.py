"""Perception maps -> ROS messages and body pose <- ROS (demos_ros.ros.map_msgs), without a node."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose
from std_msgs.msg import Header

from demos_ros.core.perception import PerceptionConfig, SceneCloud, perceive
from demos_ros.ros.map_msgs import (
    PoseMessageError,
    body_pose_arrays,
    colour_ramp,
    elevation_to_occupancy,
    occupancy_grid,
)


def pose(position=(0.0, 0.0, 0.0), xyzw=(0.0, 0.0, 0.0, 1.0)) -> Pose:
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = position
    o = msg.orientation
    o.x, o.y, o.z, o.w = xyzw
    return msg


def quaternion_product(a, b):
    """Hamilton product of (x, y, z, w) quaternions a * b."""
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)


def about(axis: str, angle: float):
    """(x, y, z, w) quaternion of a rotation by ``angle`` about world ``axis``."""
    q = [0.0, 0.0, 0.0, math.cos(angle / 2)]
    q["xyz".index(axis)] = math.sin(angle / 2)
    return tuple(q)


def test_elevation_to_occupancy_scale_empty_bins_and_transpose():
    bep = np.array([[-1.2, -0.2], [0.8, 5.0]], dtype=np.float32)  # [a, b]
    mask = np.array([[True, True], [True, False]])
    data = elevation_to_occupancy(bep, mask, -1.2, 0.8)
    # Row-major with row = b, column = a: [(a0,b0), (a1,b0), (a0,b1), (a1,b1)].
    assert data.dtype == np.int8 and data.tolist() == [0, 100, 50, -1]
    assert elevation_to_occupancy(np.full((1, 1), -9.0), np.ones((1, 1), bool), -1.2, 0.8).tolist() == [0]


def test_occupancy_grid_geometry():
    cfg = PerceptionConfig(voxel_size=0.0, S=4.0, M=5, K1=10, K2=100)
    cloud = SceneCloud.from_points(np.random.default_rng(0).uniform(-2, 2, (200, 3)), cfg)
    root, heading = np.array([1.0, 2.0, 0.5]), math.pi / 2
    p = perceive(cloud, root, heading, cfg)
    grid = occupancy_grid(Header(frame_id="map"), p, root, heading, cfg, -1.2, 0.8)
    assert (grid.info.width, grid.info.height, grid.header.frame_id) == (5, 5, "map")
    assert grid.info.resolution == pytest.approx(0.8)
    o = grid.info.origin
    # corner (-S/2, -S/2) in the body frame, turned by 90 deg: world (root x + 2, root y - 2)
    assert (o.position.x, o.position.y, o.position.z) == pytest.approx((3.0, 0.0, 0.5))
    assert 2 * math.atan2(o.orientation.z, o.orientation.w) == pytest.approx(heading)
    assert len(grid.data) == 25


def test_colour_ramp():
    rgb = colour_ramp(np.array([0.0, 1.5, 3.0, 99.0]), 0.0, 3.0)
    assert rgb.dtype == np.uint8 and rgb.shape == (4, 3)
    assert rgb[0].tolist() == [0, 0, 128] and rgb[-1].tolist() == rgb[2].tolist() == [128, 0, 0]
    assert rgb[1, 1] == 255 and rgb[1, 0] == rgb[1, 2]


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.5, 2.9])
def test_body_pose_heading_upright_pitched_and_unnormalised(yaw):
    root, heading = body_pose_arrays(pose((1.0, 2.0, 0.9), about("z", yaw)))
    assert root.tolist() == [1.0, 2.0, 0.9] and heading == pytest.approx(yaw)
    # not a unit quaternion: normalised first
    assert body_pose_arrays(pose(xyzw=tuple(3.0 * c for c in about("z", yaw))))[1] == pytest.approx(yaw)
    # pitched forward 30 deg about the body y axis: the heading stays
    q = quaternion_product(about("z", yaw), about("y", math.radians(30)))
    assert body_pose_arrays(pose(xyzw=q))[1] == pytest.approx(yaw)


@pytest.mark.parametrize("head_azimuth", [0.0, 0.7, -2.5])
def test_body_pose_heading_of_a_lying_body(head_azimuth):
    # Lie down on the back: pitch back 90 deg about the body y axis (x then points up,
    # the head, body z, points backwards: azimuth yaw + pi), after facing yaw.
    yaw = head_azimuth + math.pi
    q = quaternion_product(about("z", yaw), about("y", -math.pi / 2))
    _, heading = body_pose_arrays(pose(xyzw=q))
    # the way the body faced while it sat down: from the head to the feet
    assert math.remainder(heading - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    # face down: pitched forward 90 deg, x points down, the head ahead: feet -> head
    q = quaternion_product(about("z", yaw), about("y", math.pi / 2))
    assert math.remainder(body_pose_arrays(pose(xyzw=q))[1] - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("position, xyzw, part", [
    ((float("nan"), 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "position"),
    ((0.0, float("inf"), 0.0), (0.0, 0.0, 0.0, 1.0), "position"),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), "orientation"),  # zero
    ((0.0, 0.0, 0.0), (1e200, 1e200, 0.0, 0.0), "orientation"),  # finite, but the norm overflows
    ((0.0, 0.0, 0.0), (0.0, 0.0, float("nan"), 1.0), "orientation"),
    ((0.0, 0.0, 0.0), (1e-300, 0.0, 0.0, 0.0), "orientation"),  # practically zero
])
def test_body_pose_rejects_what_is_no_pose(position, xyzw, part):
    with pytest.raises(PoseMessageError) as info:
        body_pose_arrays(pose(position, xyzw))
    assert info.value.part == part and f"pose {part}" in str(info.value)
