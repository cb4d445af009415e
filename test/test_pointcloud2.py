"""PointCloud2 <-> numpy: every layout read from rclpy messages and from rosbags' decoding.

Each layout is built here from numpy values with an explicit structured dtype
(independent of the code under test), put into an rclpy
``sensor_msgs.msg.PointCloud2``, serialized with rclpy, and deserialized again by
``rosbags``.  The reader must return, from both objects, exactly the finite
input values in row-major order.
"""
from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from demos_ros.ros.pointcloud2 import (
    PointCloudFormatError,
    create_cloud,
    pack_rgb,
    read_points,
    unpack_rgb,
)

TYPESTORE = get_typestore(Stores.ROS2_KILTED)
PC2 = "sensor_msgs/msg/PointCloud2"
# PointField datatype of each numpy base type (written out independently of the module).
DATATYPE = {"i1": 1, "u1": 2, "i2": 3, "u2": 4, "i4": 5, "u4": 6, "f4": 7, "f8": 8}


@dataclass
class Field:
    name: str
    code: str  # numpy base type code, e.g. "f4", "u2"
    offset: int
    count: int = 1


@dataclass
class Layout:
    fields: list[Field]
    point_step: int
    height: int = 1
    width: int = 50
    row_pad: int = 0  # bytes appended after each row
    big_endian: bool = False
    bad_points: int = 0  # NaN / inf points planted in the cloud


LAYOUTS = {
    "xyz_f32": Layout([Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8)], 12),
    "xyz_f64": Layout([Field("x", "f8", 0), Field("y", "f8", 8), Field("z", "f8", 16)], 24),
    "xyz_f32_point_padding": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8)], 16),
    "velodyne": Layout(  # x y z, 4 pad, intensity, ring, 2 pad, time
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8),
         Field("intensity", "f4", 16), Field("ring", "u2", 20), Field("time", "f4", 24)], 32),
    "ouster_like": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8), Field("intensity", "f4", 16),
         Field("t", "u4", 20), Field("reflectivity", "u2", 24), Field("ring", "u2", 26),
         Field("ambient", "u2", 28), Field("range", "u4", 32)], 48, height=4, width=16, bad_points=9),
    "fields_shuffled": Layout(
        [Field("time", "f8", 0), Field("z", "f4", 8), Field("ring", "u2", 12), Field("x", "f4", 16),
         Field("intensity", "u1", 20), Field("y", "f4", 24), Field("rgb", "f4", 28)], 32),
    "all_datatypes": Layout(
        [Field("x", "f8", 0), Field("y", "f8", 8), Field("z", "f8", 16), Field("a", "i1", 24),
         Field("b", "u1", 25), Field("c", "i2", 26), Field("d", "u2", 28), Field("e", "i4", 32),
         Field("f", "u4", 36), Field("g", "f4", 40), Field("h", "f8", 48)], 56),
    "count_gt_1": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8), Field("normal", "f4", 12, 3)], 24),
    "unaligned_offsets": Layout(
        [Field("ring", "u1", 0), Field("x", "f4", 1), Field("y", "f8", 5), Field("z", "f4", 13)], 19),
    "big_endian_f32_rgb": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8), Field("rgb", "f4", 12)],
        16, big_endian=True, bad_points=3),
    "big_endian_f64_ring": Layout(
        [Field("x", "f8", 0), Field("y", "f8", 8), Field("z", "f8", 16), Field("ring", "u2", 24),
         Field("time", "f4", 28)], 32, big_endian=True),
    "organized_nan_inf": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8), Field("intensity", "f4", 12)],
        16, height=6, width=8, bad_points=11),
    "organized_row_padding": Layout(
        [Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8), Field("ring", "u2", 12)],
        16, height=5, width=7, row_pad=24, bad_points=4),
    "organized_row_padding_f64_be": Layout(
        [Field("z", "f8", 0), Field("y", "f8", 8), Field("x", "f8", 16)],
        24, height=3, width=9, row_pad=5, big_endian=True, bad_points=2),
    "empty": Layout([Field("x", "f4", 0), Field("y", "f4", 4), Field("z", "f4", 8)], 12, width=0),
}


def make_values(layout: Layout, seed: int) -> dict[str, np.ndarray]:
    """Random values per field, shape (H, W) or (H, W, count); bad points planted in x/y/z."""
    rng = np.random.default_rng(seed)
    h, w = layout.height, layout.width
    values = {}
    for f in layout.fields:
        shape = (h, w) if f.count == 1 else (h, w, f.count)
        dt = np.dtype(f.code)
        if dt.kind == "f":
            values[f.name] = rng.uniform(-50.0, 50.0, shape).astype(dt)
        else:
            info = np.iinfo(dt)
            values[f.name] = rng.integers(info.min, info.max, shape, endpoint=True, dtype=dt)
    flat = rng.choice(h * w, size=layout.bad_points, replace=False) if h * w else []
    bad = [np.nan, np.inf, -np.inf]
    for i, k in enumerate(flat):
        coord = "xyz"[i % 3]
        values[coord][k // w, k % w] = bad[i % 3]
    return values


def build_message(layout: Layout, values: dict[str, np.ndarray]) -> PointCloud2:
    """Pack ``values`` into the bytes of ``layout`` with a numpy structured dtype."""
    order = ">" if layout.big_endian else "<"
    dtype = np.dtype({
        "names": [f.name for f in layout.fields],
        "formats": [(order + f.code, (f.count,)) if f.count > 1 else order + f.code for f in layout.fields],
        "offsets": [f.offset for f in layout.fields],
        "itemsize": layout.point_step,
    })
    h, w = layout.height, layout.width
    rec = np.zeros((h, w), dtype=dtype)
    for f in layout.fields:
        rec[f.name] = values[f.name]
    row_bytes = rec.view(np.uint8).reshape(h, w * layout.point_step)  # (H, W*point_step)
    rows = np.concatenate([row_bytes, np.full((h, layout.row_pad), 0xAB, np.uint8)], axis=1)
    msg = PointCloud2()
    msg.header = Header(frame_id="lidar")
    msg.header.stamp.sec = 7
    msg.height, msg.width = h, w
    msg.fields = [PointField(name=f.name, offset=f.offset, datatype=DATATYPE[f.code], count=f.count)
                  for f in layout.fields]
    msg.is_bigendian = layout.big_endian
    msg.point_step = layout.point_step
    msg.row_step = w * layout.point_step + layout.row_pad
    msg.is_dense = layout.bad_points == 0
    data = array.array("B")
    data.frombytes(rows.tobytes())
    msg.data = data
    return msg


def via_rosbags(msg: PointCloud2):
    """The same message, serialized by rclpy and decoded by rosbags."""
    return TYPESTORE.deserialize_cdr(serialize_message(msg), PC2)


def expected(layout: Layout, values: dict[str, np.ndarray]):
    """Row-major finite points computed straight from the input values."""
    h, w = layout.height, layout.width
    flat = {k: v.reshape((h * w,) + v.shape[2:]) for k, v in values.items()}  # (H*W[, C])
    finite = np.isfinite(flat["x"]) & np.isfinite(flat["y"]) & np.isfinite(flat["z"])
    return {k: v[finite] for k, v in flat.items()}


def extras_of(layout: Layout) -> list[str]:
    return [f.name for f in layout.fields if f.name not in ("x", "y", "z")]


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_reader_matches_input_on_rclpy_and_rosbags_messages(name):
    layout = LAYOUTS[name]
    values = make_values(layout, seed=sorted(LAYOUTS).index(name))
    msg = build_message(layout, values)
    decoded = via_rosbags(msg)
    want = expected(layout, values)
    n_finite = layout.height * layout.width - layout.bad_points
    assert want["x"].shape[0] == n_finite

    for source in (msg, decoded):
        got = read_points(source, extras_of(layout))
        assert len(got) == n_finite
        for axis in "xyz":
            arr = getattr(got, axis)
            assert arr.dtype == np.float32 and arr.shape == (n_finite,)
            np.testing.assert_array_equal(arr, want[axis].astype(np.float32))
        assert np.isfinite(got.xyz()).all()
        for extra in extras_of(layout):
            arr = got.fields[extra]
            assert arr.dtype == np.dtype(want[extra].dtype).newbyteorder("=")
            np.testing.assert_array_equal(arr, want[extra])


def test_rosbags_and_rclpy_decode_the_same_fields():
    layout = LAYOUTS["ouster_like"]
    msg = build_message(layout, make_values(layout, seed=1))
    decoded = via_rosbags(msg)
    assert (decoded.height, decoded.width, decoded.point_step, decoded.row_step) == (
        msg.height, msg.width, msg.point_step, msg.row_step)
    assert [(f.name, f.offset, f.datatype, f.count) for f in decoded.fields] == [
        (f.name, f.offset, f.datatype, f.count) for f in msg.fields]
    np.testing.assert_array_equal(decoded.data, np.frombuffer(msg.data, np.uint8))


def test_plain_float32_layout_is_zero_copy():
    layout = LAYOUTS["xyz_f32"]
    msg = build_message(layout, make_values(layout, seed=3))
    buf = np.frombuffer(msg.data, np.uint8)
    got = read_points(msg)
    assert not got.copied
    for axis in (got.x, got.y, got.z):
        assert np.shares_memory(axis, buf)
    decoded = via_rosbags(msg)
    got_b = read_points(decoded)
    assert not got_b.copied and np.shares_memory(got_b.x, decoded.data)
    # Asking for contiguous arrays copies them.
    forced = read_points(msg, contiguous=True)
    assert forced.copied and forced.x.flags.c_contiguous and not np.shares_memory(forced.x, buf)
    np.testing.assert_array_equal(forced.x, got.x)


@pytest.mark.parametrize("name", ["xyz_f64", "big_endian_f32_rgb", "organized_row_padding", "organized_nan_inf"])
def test_layouts_that_need_a_copy_return_contiguous_float32(name):
    layout = LAYOUTS[name]
    msg = build_message(layout, make_values(layout, seed=4))
    got = read_points(msg)
    assert got.copied
    for axis in (got.x, got.y, got.z):
        assert axis.flags.c_contiguous and axis.dtype == np.float32
        assert not np.shares_memory(axis, np.frombuffer(msg.data, np.uint8))


def _plain(**changes) -> PointCloud2:
    layout = LAYOUTS["velodyne"]
    msg = build_message(layout, make_values(layout, seed=5))
    for key, value in changes.items():
        setattr(msg, key, value)
    return msg


def _with_field(name: str, **changes) -> PointCloud2:
    msg = _plain()
    fields = list(msg.fields)
    for f in fields:
        if f.name == name:
            for key, value in changes.items():
                setattr(f, key, value)
    msg.fields = fields
    return msg


def _truncated() -> PointCloud2:
    msg = _plain()
    msg.data = msg.data[:-5]
    return msg


ERROR_CASES = {
    "truncated": (_truncated, "data", "truncated"),
    "row_step_too_small": (lambda: _plain(row_step=_plain().row_step - 1), "row_step", "width*point_step"),
    "height_mismatch": (lambda: _plain(height=2), "data", "row_step*height"),
    "missing_x": (lambda: _plain(fields=[f for f in _plain().fields if f.name != "x"]), "x", "missing"),
    "missing_z": (lambda: _plain(fields=[f for f in _plain().fields if f.name != "z"]), "z", "missing"),
    "unknown_datatype": (lambda: _with_field("intensity", datatype=9), "intensity", "unknown datatype 9"),
    "beyond_point_step": (lambda: _with_field("time", offset=30), "time", "beyond point_step"),
    "xyz_count": (lambda: _with_field("y", count=2), "y", "count is 2"),
    "integer_coordinates": (lambda: _with_field("z", datatype=4), "z", "UINT16"),
    "zero_point_step": (lambda: _plain(point_step=0, row_step=0, data=[]), "point_step", "> 0"),
    "duplicate_field": (lambda: _plain(fields=list(_plain().fields) + [list(_plain().fields)[3]]),
                        "intensity", "twice"),
}


@pytest.mark.parametrize("case", sorted(ERROR_CASES))
def test_inconsistent_message_raises_error_naming_the_field(case):
    make, field, words = ERROR_CASES[case]
    msg = make()
    with pytest.raises(PointCloudFormatError) as info:
        read_points(msg)
    assert info.value.field == field
    assert f"'{field}'" in str(info.value) and words in str(info.value)
    assert isinstance(info.value, ValueError)


def test_requested_missing_extra_field_is_named():
    with pytest.raises(PointCloudFormatError, match="'rgb'"):
        read_points(_plain(), ["rgb"])


def test_create_cloud_round_trip_through_rclpy_and_rosbags():
    rng = np.random.default_rng(9)
    xyz = rng.uniform(-5, 5, (300, 3))
    xyz[17, 2] = np.nan
    rgb = rng.integers(0, 256, (300, 3), dtype=np.uint8)
    header = Header(frame_id="map")
    header.stamp.sec, header.stamp.nanosec = 12, 345
    msg = create_cloud(header, xyz, rgb)
    # The standard packed layout RViz reads.
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("rgb", 12, 7, 1)]
    assert (msg.point_step, msg.row_step, msg.height, msg.width) == (16, 16 * 300, 1, 300)
    assert not msg.is_bigendian and not msg.is_dense

    keep = np.isfinite(xyz).all(axis=1)
    again = deserialize_message(serialize_message(msg), PointCloud2)
    decoded = via_rosbags(msg)
    assert decoded.header.frame_id == "map" and decoded.header.stamp.nanosec == 345
    for source in (msg, again, decoded):
        got = read_points(source, ["rgb"])
        np.testing.assert_array_equal(got.xyz(), xyz[keep].astype(np.float32))
        np.testing.assert_array_equal(unpack_rgb(got.fields["rgb"]), rgb[keep])

    plain = create_cloud("base_link", xyz[keep], stamp=header.stamp)
    assert plain.point_step == 12 and plain.is_dense
    assert plain.header.frame_id == "base_link" and plain.header.stamp.sec == 12
    np.testing.assert_array_equal(read_points(via_rosbags(plain)).xyz(), xyz[keep].astype(np.float32))


def test_packed_rgb_is_0x00rrggbb():
    rgb = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [1, 2, 3]], dtype=np.uint8)
    packed = pack_rgb(rgb)
    assert packed.dtype == np.float32
    assert packed.view(np.uint32).tolist() == [0xFF0000, 0x00FF00, 0x0000FF, 0x010203]
    # Little-endian bytes of one point: B, G, R, 0.
    assert packed[3:].tobytes() == bytes([3, 2, 1, 0])
    np.testing.assert_array_equal(unpack_rgb(packed), rgb)
    # A packed float passes through create_cloud unchanged.
    msg = create_cloud(Header(frame_id="map"), np.zeros((4, 3)), packed)
    np.testing.assert_array_equal(unpack_rgb(read_points(msg, ["rgb"]).fields["rgb"]), rgb)


def test_create_cloud_rejects_bad_shapes():
    with pytest.raises(PointCloudFormatError, match="'xyz'"):
        create_cloud(Header(), np.zeros((5, 2)))
    with pytest.raises(PointCloudFormatError, match="'rgb'"):
        create_cloud(Header(), np.zeros((5, 3)), np.zeros((4, 3), np.uint8))
    with pytest.raises(PointCloudFormatError, match="'rgb'"):
        create_cloud(Header(), np.zeros((2, 3)), np.array([[300, 0, 0], [0, 0, 0]]))


@pytest.mark.parametrize("bigendian", [False, True])
def test_float64_beyond_float32_range_is_an_error_not_a_dropped_point(bigendian):
    order = ">" if bigendian else "<"
    rec = np.zeros(3, dtype=np.dtype([("x", order + "f8"), ("y", order + "f8"), ("z", order + "f8")]))
    rec["y"] = [0.0, 1e300, np.nan]  # finite but not a float32; NaN is simply dropped
    msg = PointCloud2(height=1, width=3, is_bigendian=bigendian, point_step=24, row_step=72)
    msg.fields = [PointField(name=n, offset=8 * i, datatype=8, count=1) for i, n in enumerate("xyz")]
    msg.data = array.array("B", rec.tobytes())
    with pytest.raises(PointCloudFormatError, match="1e\\+300") as info:
        read_points(msg)
    assert info.value.field == "y"
    rec["y"][1] = 2.5
    msg.data = array.array("B", rec.tobytes())
    assert read_points(msg).y.tolist() == [0.0, 2.5]
