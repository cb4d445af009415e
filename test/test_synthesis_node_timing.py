"""What keeps the synthesis node's ticks short: heavy outputs one body per tick, a frozen start-up heap."""
from __future__ import annotations

import gc
import time

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from demos_ros.ros.body_markers import body_markers
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.synthesis_settings import SynthesisSettings
from synthesis_node_driver import in_process_node
from synthesis_scenes import furnished_cloud

IDS = ("a", "b", "c")


@pytest.fixture(scope="module")
def node():
    with in_process_node(SynthesisSettings(bodies=IDS, start=(-1.5, 0.0, 0.0), body_spacing=0.6,
                                           mesh_rate_hz=30.0, motion_rate_hz=0.0, path_rate_hz=0.0,
                                           body_points_rate_hz=0.0, ingest_process=False)) as n:
        n.markers = []
        n._marker_pub.publish = lambda raw: n.markers.append(deserialize_message(raw, MarkerArray))  # each tick's
        yield n


def _markers(raw: bytes) -> MarkerArray:
    return deserialize_message(raw, MarkerArray)


def _meshes(arr: MarkerArray) -> list[int]:
    return sorted(m.id for m in arr.markers if m.ns == "mesh")


def test_each_tick_carries_one_bodys_mesh_the_bodies_in_turn(node):
    node._on_cloud(create_cloud(Header(frame_id="map"), furnished_cloud()))
    deadline = time.monotonic() + 10.0
    while node._cloud is None and time.monotonic() < deadline:
        node._on_tick()
        time.sleep(0.02)
    assert node._cloud is not None, "the scene was not prepared within 10 s"
    node.markers.clear()
    for _ in range(7):
        node._on_tick()
        time.sleep(1.0 / 30)                                        # the mesh is due on every tick
    meshes = [_meshes(a) for a in node.markers if _meshes(a)]
    assert all(len(m) == 1 for m in meshes), meshes                  # never every body's mesh on one tick
    order = [m[0] for m in meshes]
    assert len(order) >= 3 and order[:3] in ([0, 1, 2], [1, 2, 0], [2, 0, 1])   # each body in turn
    assert all(sorted(m.id for m in a.markers if m.ns == "skeleton") == [0, 1, 2] for a in node.markers)


def test_mesh_markers_only_for_the_bodies_asked_for(node):
    frame = node._frame
    mesh = node._surface.mesh(frame)                                # (3, C, 3)
    header = Header(frame_id="map")
    assert _meshes(_markers(body_markers(header, frame, IDS, mesh, node._surface.mesh_faces))) == [0, 1, 2]
    one = _markers(body_markers(header, frame, IDS, mesh, node._surface.mesh_faces, mesh_bodies=(1,)))
    assert _meshes(one) == [1]
    tri = next(m for m in one.markers if m.ns == "mesh")
    assert len(tri.points) == 3 * len(node._surface.mesh_faces)
    np.testing.assert_allclose(tri.points[0].x, mesh[1][node._surface.mesh_faces[0, 0], 0], atol=1e-6)


def test_the_start_up_heap_is_out_of_the_collectors_reach(node):
    # a full collection walks only what was allocated after start-up, not the networks, torch and rclpy
    assert gc.get_freeze_count() > 10_000
