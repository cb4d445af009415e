"""ROS 2 node that publishes a point-cloud file as a static scene.

    ros2 run demos_ros cloud_file_node --ros-args -p file:=/data/room.ply
    ros2 run demos_ros cloud_file_node --ros-args -p file:=scan.pcd -p frame_id:=camera \\
        -p translation:="[0.0, 0.0, 1.2]" -p rotation:="[-0.5, 0.5, -0.5, 0.5]"

Reads the file once at start-up: PLY or PCD through open3d (points, and the
per-point colours when the file has them), or NPY (a float ``(N, 3)`` array of
x, y, z).  Non-finite points are dropped.  An optional static transform
(``translation`` (m) and ``rotation``, a quaternion x, y, z, w as in
geometry_msgs) maps the file's points into ``frame_id`` before publishing:
``p_frame = R(rotation) p_file + translation``; the default is the identity.

Publishes ``cloud`` (sensor_msgs/PointCloud2, relative, remap it) with the
latched profile (reliable, transient local): it is sent once at start-up and
then every ``1 / rate_hz`` seconds with a fresh stamp.  Best-effort and
reliable subscribers both receive it.  With ``rate_hz`` = 0 it is sent once:
subscribers that join later get it only when they ask for transient-local
durability (RViz: Durability Policy "Transient Local"); a volatile subscriber
such as synthesis_node's ``cloud`` input needs ``rate_hz`` > 0 (default 1 Hz).

A missing, unreadable or empty file, or a bad transform, is a fatal log line
naming the file (or parameter) and exit status 2.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from demos_ros.core import rotations
from demos_ros.ros import qos
from demos_ros.ros.pointcloud2 import create_cloud
from demos_ros.ros.spinning import fatal_on, run

NODE_NAME = "cloud_file_node"
SUFFIXES = (".ply", ".pcd", ".npy")


class CloudFileError(Exception):
    """A cloud file that cannot be published (missing, unreadable, empty, wrong shape, bad transform)."""


@dataclass(frozen=True)
class CloudFileSettings:
    """The node's parameters (described in :func:`declare_parameters`)."""
    file: str = ""
    frame_id: str = "map"
    rate_hz: float = 1.0
    translation: tuple[float, ...] = (0.0, 0.0, 0.0)
    rotation: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class SceneCloud:
    """Points read from a file, already in the published frame."""
    xyz: np.ndarray            # (N, 3) float32
    rgb: np.ndarray | None     # (N, 3) uint8 colours, or None when the file has none


def read_cloud_file(path: str | Path) -> SceneCloud:
    """The finite points (and colours) of a PLY, PCD or NPY file.

    Raises :class:`CloudFileError` naming the file when it is missing, of an
    unknown kind, unreadable, has the wrong shape or holds no finite point.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not str(path) or path == Path("."):
        raise CloudFileError("no cloud file given: set the 'file' parameter to a .ply, .pcd or .npy file")
    if suffix not in SUFFIXES:
        raise CloudFileError(f"'{path}': unknown kind of cloud file '{suffix}'; use one of {', '.join(SUFFIXES)}")
    if not path.is_file():
        raise CloudFileError(f"'{path}': no such file")
    rgb = None
    if suffix == ".npy":
        try:
            xyz = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise CloudFileError(f"'{path}': cannot be read as a NumPy array ({exc})") from exc
        if xyz.ndim != 2 or xyz.shape[1] != 3 or xyz.dtype.kind not in "fiu":
            raise CloudFileError(f"'{path}': expected a numeric (N, 3) array of x, y, z, got {xyz.dtype} {xyz.shape}")
    else:
        import open3d as o3d  # heavy (≈1 s): only for the file kinds that need it

        pcd = o3d.io.read_point_cloud(str(path), format="auto", remove_nan_points=False,
                                      remove_infinite_points=False)
        xyz = np.asarray(pcd.points)  # (N, 3) float64
        if pcd.has_colors():
            rgb = np.clip(np.round(np.asarray(pcd.colors) * 255.0), 0, 255).astype(np.uint8)  # (N, 3)
        if len(xyz) == 0:
            raise CloudFileError(f"'{path}': open3d read no points (not a point-cloud {suffix[1:].upper()} "
                                 "file, corrupt, or empty)")
    finite = np.isfinite(xyz).all(axis=1)  # (N,)
    if not finite.any():
        raise CloudFileError(f"'{path}': holds no finite point")
    return SceneCloud(np.ascontiguousarray(xyz[finite], np.float32), None if rgb is None else rgb[finite])


def transform_cloud(cloud: SceneCloud, translation, rotation_xyzw) -> SceneCloud:
    """``cloud`` moved by p' = R p + t, R from the quaternion (x, y, z, w), normalised.

    Raises :class:`CloudFileError` for a translation that is not 3 finite
    numbers or a quaternion that is not 4 finite numbers of non-zero norm.
    """
    t = np.asarray(translation, np.float64)
    q = np.asarray(rotation_xyzw, np.float64)
    if t.shape != (3,) or not np.isfinite(t).all():
        raise CloudFileError(f"parameter 'translation' must be 3 finite numbers [x, y, z] (m), got {list(t)}")
    if q.shape != (4,) or not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
        raise CloudFileError(f"parameter 'rotation' must be a quaternion [x, y, z, w] of non-zero norm, got {list(q)}")
    R = rotations.quaternion_to_matrix(q[[3, 0, 1, 2]] / np.linalg.norm(q))  # (3, 3); core order is w, x, y, z
    xyz = (cloud.xyz.astype(np.float64) @ R.T + t).astype(np.float32)  # (N, 3)
    return SceneCloud(xyz, cloud.rgb)


def declare_parameters(node: Node, settings: CloudFileSettings, *, ignore_override: bool = False) -> CloudFileSettings:
    """Declare the node's parameters on ``node``; the settings they hold (overrides win)."""
    descriptors = {
        "file": ParameterDescriptor(description="PLY or PCD (read by open3d) or NPY ((N, 3) x, y, z) file",
                                    read_only=True),
        "frame_id": ParameterDescriptor(description="frame of the published cloud (after the transform)",
                                        read_only=True),
        "rate_hz": ParameterDescriptor(
            description="re-publishing rate (Hz) with a fresh stamp; 0 = publish once (latched)", read_only=True,
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=100.0, step=0.0)]),
        "translation": ParameterDescriptor(description="static transform file -> frame_id: translation [x, y, z] (m)",
                                           read_only=True),
        "rotation": ParameterDescriptor(
            description="static transform file -> frame_id: rotation quaternion [x, y, z, w]", read_only=True),
    }
    values = {}
    for f in fields(CloudFileSettings):
        default = getattr(settings, f.name)
        param = node.declare_parameter(f.name, list(default) if isinstance(default, tuple) else default,
                                       descriptors[f.name], ignore_override=ignore_override)
        values[f.name] = tuple(param.value) if isinstance(default, tuple) else param.value
    return CloudFileSettings(**values)


class CloudFileNode(Node):
    """Publishes one cloud (already read and transformed) on ``cloud``, latched, at ``rate_hz``."""

    def __init__(self, cloud: SceneCloud, settings: CloudFileSettings, **node_kwargs) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        declare_parameters(self, settings, ignore_override=True)
        self._cloud = cloud
        self._frame_id = settings.frame_id
        self._pub = self.create_publisher(PointCloud2, "cloud", qos.latched())
        self._publish()
        if settings.rate_hz > 0.0:
            self.create_timer(1.0 / settings.rate_hz, self._publish)
        every = f"every {1.0 / settings.rate_hz:g} s" if settings.rate_hz > 0.0 else "once (latched)"
        self.get_logger().info(
            f"'{settings.file}': {len(cloud.xyz)} points{' with colours' if cloud.rgb is not None else ''}, "
            f"publishing '{self._pub.topic_name}' in frame '{self._frame_id}' {every}")

    def _publish(self) -> None:
        header = Header(frame_id=self._frame_id, stamp=self.get_clock().now().to_msg())
        self._pub.publish(create_cloud(header, self._cloud.xyz, self._cloud.rgb))


def read_settings() -> CloudFileSettings:
    """The parameters as given on the command line / in parameter files (a short-lived reader node)."""
    reader = Node(NODE_NAME, start_parameter_services=False, enable_rosout=False)
    try:
        return declare_parameters(reader, CloudFileSettings())
    finally:
        reader.destroy_node()


def make_node() -> CloudFileNode:
    """Read the parameters and the file, transform the points, then build the node."""
    settings = read_settings()
    cloud = transform_cloud(read_cloud_file(settings.file), settings.translation, settings.rotation)
    return CloudFileNode(cloud, settings)


#: Exit status 2 with a fatal log line for a file that cannot be published or a bad parameter.
report_error = fatal_on(NODE_NAME, [(CloudFileError, "cannot publish the cloud file: {exc}"),
                                    (ParameterException, "bad parameter: {exc}")])

def main(args=None) -> None:
    run(make_node, args, on_error=report_error)


if __name__ == "__main__":
    main()
