"""sensor_msgs/PointCloud2 <-> numpy, without sensor_msgs_py.

Reading (:func:`read_points`) works on any object with the PointCloud2 fields
(``height, width, fields, is_bigendian, point_step, row_step, data``): an rclpy
message, a ``rosbags`` deserialized message, or a plain namespace.  It needs no
ROS import.  Writing (:func:`create_cloud`) builds an rclpy
``sensor_msgs.msg.PointCloud2`` in the packed layout RViz understands
(x, y, z FLOAT32 + optional rgb as a packed FLOAT32).

Layout handled by the reader
----------------------------
* x/y/z as FLOAT32 or FLOAT64, ``count == 1``, any offsets, any field order;
  extra fields (rgb, intensity, ring, time, ...) of every PointField datatype,
  ``count >= 1`` (returned as ``(N, count)``);
* ``point_step`` padding after/between fields, ``row_step`` padding after rows;
* big- or little-endian data (``is_bigendian``);
* organized clouds (``height > 1``): points are flattened row-major,
  flat index = ``row * width + column`` (row = 0..height-1, column = 0..width-1),
  then non-finite points (any of x, y, z NaN/inf) are dropped whatever
  ``is_dense`` claims;
* a finite FLOAT64 coordinate beyond the float32 range raises
  PointCloudFormatError (it cannot be read as float32).

Zero-copy and when a copy happens
---------------------------------
The x, y, z arrays are ``np.ndarray`` views over ``msg.data`` with stride
``point_step`` (no copy) when *all* of these hold: the coordinates are FLOAT32
in the machine's byte order, rows are not padded (``row_step == width *
point_step``) or ``height == 1``, and every point is finite.  Otherwise (float64,
foreign byte order, row padding, dropped points, or ``contiguous=True``) each
array is a fresh C-contiguous float32 copy.  ``CloudPoints.copied`` says which
case happened.  Views keep ``msg.data`` alive; they are read-only when the
buffer is (``bytes``), writable otherwise, so do not modify them unless the
message is yours.  Extra fields follow the same rule with their own dtype.
"""
from __future__ import annotations

import array
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

import numpy as np

__all__ = [
    "DATATYPES",
    "PointCloudFormatError",
    "CloudPoints",
    "read_points",
    "create_cloud",
    "pack_rgb",
    "unpack_rgb",
]

# PointField datatype constants (sensor_msgs/PointField) -> numpy base type.
INT8, UINT8, INT16, UINT16, INT32, UINT32, FLOAT32, FLOAT64 = range(1, 9)
DATATYPES: Mapping[int, np.dtype] = {
    INT8: np.dtype(np.int8),
    UINT8: np.dtype(np.uint8),
    INT16: np.dtype(np.int16),
    UINT16: np.dtype(np.uint16),
    INT32: np.dtype(np.int32),
    UINT32: np.dtype(np.uint32),
    FLOAT32: np.dtype(np.float32),
    FLOAT64: np.dtype(np.float64),
}
_DATATYPE_NAMES = {
    INT8: "INT8", UINT8: "UINT8", INT16: "INT16", UINT16: "UINT16",
    INT32: "INT32", UINT32: "UINT32", FLOAT32: "FLOAT32", FLOAT64: "FLOAT64",
}
_XYZ = ("x", "y", "z")


class PointCloudFormatError(ValueError):
    """A PointCloud2 whose layout is inconsistent or unsupported.

    The message names the offending field (or header member) and what is
    wrong with it.  ``field`` holds that name.
    """

    def __init__(self, field_name: str, problem: str) -> None:
        super().__init__(f"PointCloud2 '{field_name}': {problem}")
        self.field = field_name


@dataclass(frozen=True, eq=False)
class CloudPoints:
    """Finite points of one cloud as a structure of arrays.

    x, y, z: ``(N,)`` float32 each (N = finite points, row-major order).
    fields: requested extra fields, ``(N,)`` or ``(N, count)`` in their
    PointField dtype (native byte order).
    copied: False when x, y, z are zero-copy views over ``msg.data``.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    fields: Mapping[str, np.ndarray] = field(default_factory=dict)
    copied: bool = True

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def xyz(self) -> np.ndarray:
        """The points stacked as a new ``(N, 3)`` float32 array."""
        return np.stack((self.x, self.y, self.z), axis=1)  # (N, 3)


# ---------------------------------------------------------------- reading


def _as_bytes_view(data: Any) -> np.ndarray:
    """``msg.data`` as a flat uint8 array, without copying when it is a buffer."""
    try:
        buf = np.frombuffer(data, dtype=np.uint8)
    except TypeError:  # a list of ints (messages built by hand)
        buf = np.asarray(data, dtype=np.uint8)
    return buf.reshape(-1)


def _field_specs(msg: Any) -> dict[str, tuple[int, np.dtype, int]]:
    """Validate ``msg.fields``; return name -> (offset, dtype in the message's byte order, count)."""
    point_step = int(msg.point_step)
    order = ">" if msg.is_bigendian else "<"
    specs: dict[str, tuple[int, np.dtype, int]] = {}
    datatypes: dict[str, int] = {}
    for f in msg.fields:
        name = str(f.name)
        if name in specs:
            raise PointCloudFormatError(name, "field appears twice in 'fields'")
        datatype = int(f.datatype)
        if datatype not in DATATYPES:
            raise PointCloudFormatError(
                name, f"unknown datatype {datatype} (PointField defines 1..8, INT8..FLOAT64)")
        base = DATATYPES[datatype].newbyteorder(order)
        offset, count = int(f.offset), int(f.count)
        if count < 1:
            raise PointCloudFormatError(name, f"count is {count}; it must be >= 1")
        if offset < 0:
            raise PointCloudFormatError(name, f"negative offset {offset}")
        end = offset + base.itemsize * count
        if end > point_step:
            raise PointCloudFormatError(
                name, f"bytes {offset}..{end} extend beyond point_step {point_step}")
        specs[name] = (offset, base, count)
        datatypes[name] = datatype
    for name in _XYZ:
        if name not in specs:
            present = ", ".join(specs) or "none"
            raise PointCloudFormatError(name, f"missing coordinate field (fields present: {present})")
        _, base, count = specs[name]
        if count != 1:
            raise PointCloudFormatError(name, f"count is {count}; coordinates need count == 1")
        if base.kind != "f":
            raise PointCloudFormatError(
                name, f"datatype {_DATATYPE_NAMES[datatypes[name]]}; coordinates must be FLOAT32 or FLOAT64")
    return specs


def _check_geometry(msg: Any, nbytes: int) -> tuple[int, int, int, int]:
    height, width = int(msg.height), int(msg.width)
    point_step, row_step = int(msg.point_step), int(msg.row_step)
    if height < 0 or width < 0:
        raise PointCloudFormatError("height/width", f"negative size {height}x{width}")
    if point_step <= 0:
        raise PointCloudFormatError("point_step", f"is {point_step}; it must be > 0")
    if row_step < width * point_step:
        raise PointCloudFormatError(
            "row_step", f"is {row_step}, less than width*point_step = {width}*{point_step}")
    if nbytes != row_step * height:
        raise PointCloudFormatError(
            "data", f"has {nbytes} bytes, expected row_step*height = {row_step}*{height} "
            f"= {row_step * height} (truncated or inconsistent message)")
    return height, width, point_step, row_step


def _field_view(buf: np.ndarray, offset: int, dtype: np.dtype, count: int,
                height: int, width: int, point_step: int, row_step: int) -> np.ndarray:
    """Strided view ``(height, width[, count])`` of one field over ``buf``."""
    shape: tuple[int, ...] = (height, width)
    strides: tuple[int, ...] = (row_step, point_step)
    if count > 1:
        shape, strides = shape + (count,), strides + (dtype.itemsize,)
    if height * width == 0:
        return np.empty(shape, dtype=dtype)
    return np.ndarray(shape, dtype=dtype, buffer=buf, offset=offset, strides=strides)


def _flatten(view: np.ndarray, native: np.dtype, keep: np.ndarray | None,
             contiguous: bool, rows_padded: bool) -> tuple[np.ndarray, bool]:
    """(H, W[, C]) view -> (N[, C]) in ``native`` dtype; returns (array, copied)."""
    h, w = view.shape[:2]
    flat = view.reshape((h * w,) + view.shape[2:])  # (H*W[, C]); a view unless rows are padded
    copied = rows_padded or flat.size == 0
    if keep is not None:
        flat, copied = flat[keep], True
    if flat.dtype != native:
        flat, copied = flat.astype(native), True
    if contiguous and not flat.flags.c_contiguous:
        flat, copied = np.ascontiguousarray(flat), True
    return flat, copied


def read_points(msg: Any, fields: Iterable[str] = (), *, contiguous: bool = False) -> CloudPoints:
    """Finite x, y, z (float32) and the requested extra ``fields`` of a PointCloud2.

    ``msg`` is any object with the PointCloud2 members (rclpy or rosbags).
    ``fields`` names extra fields to return (e.g. ``("rgb", "intensity")``).
    ``contiguous=True`` forces C-contiguous copies; by default x, y, z are
    zero-copy strided views whenever the layout allows (see module docstring).

    Raises PointCloudFormatError (a ValueError) naming the field at fault for a
    truncated or inconsistent message.
    """
    buf = _as_bytes_view(msg.data)
    height, width, point_step, row_step = _check_geometry(msg, buf.shape[0])
    specs = _field_specs(msg)
    wanted = list(fields)
    for name in wanted:
        if name not in specs:
            raise PointCloudFormatError(name, f"requested field not in cloud (present: {', '.join(specs)})")

    def view(name: str) -> np.ndarray:
        offset, dtype, count = specs[name]
        return _field_view(buf, offset, dtype, count, height, width, point_step, row_step)

    vx, vy, vz = (view(n) for n in _XYZ)  # (H, W) each
    finite = np.isfinite(vx) & np.isfinite(vy) & np.isfinite(vz)  # (H, W)
    keep = None if finite.all() else finite.reshape(-1)  # (H*W,)
    f32 = np.dtype(np.float32)
    padded = height > 1 and row_step != width * point_step
    with np.errstate(over="ignore"):  # FLOAT64 beyond the float32 range: reported below
        (x, cx), (y, cy), (z, cz) = (_flatten(v, f32, keep, contiguous, padded) for v in (vx, vy, vz))
    for name, v, a in zip(_XYZ, (vx, vy, vz), (x, y, z)):
        if v.dtype.itemsize == 8 and not np.isfinite(a).all():
            flat = v.reshape(-1) if keep is None else v.reshape(-1)[keep]  # (N,) float64 kept values
            raise PointCloudFormatError(
                name, f"FLOAT64 value {float(flat[~np.isfinite(a)][0]):g} is beyond the float32 range "
                "(3.4e38) coordinates are read in; a wrong is_bigendian flag or field offset gives such values")
    extras = {}
    for name in wanted:
        arr, _ = _flatten(view(name), specs[name][1].newbyteorder("="), keep, contiguous, padded)
        extras[name] = arr
    return CloudPoints(x=x, y=y, z=z, fields=extras, copied=cx or cy or cz)


# ---------------------------------------------------------------- colour


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """``(N, 3)`` uint8 colours -> ``(N,)`` float32 in RViz's packed 'rgb' form.

    The float's 4 bytes, read as a uint32, are ``0x00RRGGBB``.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise PointCloudFormatError("rgb", f"colours must be (N, 3), got shape {rgb.shape}")
    if rgb.dtype != np.uint8:
        if rgb.dtype.kind not in "iu" or rgb.size and (rgb.min() < 0 or rgb.max() > 255):
            raise PointCloudFormatError("rgb", "colours must be integers in 0..255 (uint8)")
        rgb = rgb.astype(np.uint8)
    r, g, b = (rgb[:, i].astype(np.uint32) for i in range(3))  # (N,) each
    packed = (r << 16) | (g << 8) | b  # (N,) uint32
    return packed.view(np.float32)


def unpack_rgb(packed: np.ndarray) -> np.ndarray:
    """Inverse of :func:`pack_rgb`: ``(N,)`` packed float32 (or uint32) -> ``(N, 3)`` uint8."""
    packed = np.ascontiguousarray(packed)
    u = packed.view(np.uint32) if packed.dtype.itemsize == 4 else packed.astype(np.uint32)
    return np.stack(((u >> 16) & 255, (u >> 8) & 255, u & 255), axis=1).astype(np.uint8)  # (N, 3)


# ---------------------------------------------------------------- writing


def create_cloud(header: Any, xyz: np.ndarray, rgb: np.ndarray | None = None, *, stamp: Any = None):
    """A ``sensor_msgs/PointCloud2`` with x, y, z FLOAT32 (+ rgb FLOAT32 packed).

    header: a ``std_msgs/Header``, or a frame id (str) with ``stamp`` a
    ``builtin_interfaces/Time`` (default: zero time).
    xyz: ``(N, 3)`` points (any float dtype; stored as float32).
    rgb: optional ``(N, 3)`` uint8 colours or ``(N,)`` float32 already packed
    with :func:`pack_rgb`.  Unorganized (height 1), little-endian, no padding:
    ``point_step`` 12 (xyz) or 16 (xyzrgb); ``is_dense`` is True only when
    every point is finite.
    """
    from sensor_msgs.msg import PointCloud2, PointField  # ROS import kept local: reading needs none
    from std_msgs.msg import Header

    if isinstance(header, str):
        header = Header(frame_id=header) if stamp is None else Header(frame_id=header, stamp=stamp)

    xyz = np.asarray(xyz)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise PointCloudFormatError("xyz", f"points must be (N, 3), got shape {xyz.shape}")
    n = xyz.shape[0]
    names = ["x", "y", "z"]
    if rgb is not None:
        rgb = np.asarray(rgb)
        if rgb.ndim == 1 and rgb.dtype == np.float32:
            packed = rgb
        else:
            packed = pack_rgb(rgb)
        if packed.shape[0] != n:
            raise PointCloudFormatError("rgb", f"{packed.shape[0]} colours for {n} points")
        names.append("rgb")
    rec = np.empty(n, dtype=np.dtype({"names": names, "formats": ["<f4"] * len(names)}))
    rec["x"], rec["y"], rec["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        rec["rgb"] = packed
    msg = PointCloud2()
    msg.header = header
    msg.height, msg.width = 1, n
    msg.fields = [PointField(name=nm, offset=4 * i, datatype=FLOAT32, count=1)
                  for i, nm in enumerate(names)]
    msg.is_bigendian = False
    msg.point_step = rec.dtype.itemsize
    msg.row_step = msg.point_step * n
    msg.is_dense = bool(np.isfinite(xyz).all())
    data = array.array("B")
    data.frombytes(rec.view(np.uint8))  # one copy into the message's buffer
    msg.data = data
    return msg
