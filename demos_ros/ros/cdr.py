"""The node's large messages encoded straight to CDR bytes, so a tick builds no Point objects.

Building a ``visualization_msgs/Marker`` with 3.7 k ``geometry_msgs/Point`` objects, or a
``nav_msgs/Path`` of 60 ``PoseStamped``, costs milliseconds in Python, and as much again when
rclpy converts them for the middleware.  ``Publisher.publish`` also takes the serialised
message (``bytes``): this module writes those bytes from numpy arrays in one pass.

The encoding is the one ``rclpy.serialization.serialize_message`` produces with rmw_fastrtps
(plain CDR, little endian: the 4-byte encapsulation header ``00 01 00 00``, then every
primitive aligned to its size, at most 8, counted from the end of that header; a string is its
byte length + 1 as uint32, its UTF-8 bytes and a NUL; a sequence its length as uint32, then
its elements).  The tests decode every message written here with
``rclpy.serialization.deserialize_message`` and compare it with the same message built from
Python objects.

* :class:`CdrWriter`: the primitives, strings, numpy arrays and sequences;
* :func:`write_header`, :func:`write_marker`: ``std_msgs/Header`` and ``visualization_msgs/Marker``
  (a MarkerArray is a uint32 count and its markers: :func:`marker_array`);
* :func:`path_bytes`: a ``nav_msgs/Path`` from (K, 3) positions and (K, 4) xyzw quaternions.
"""
from __future__ import annotations

import functools
import struct
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Time

__all__ = ["CdrWriter", "write_header", "write_marker", "marker_array", "path_bytes", "BodyFrameFields",
           "write_body_frames", "body_frame_bytes", "motion_bytes", "stamp_ns", "ENCAPSULATION"]

#: CDR, little endian (what rmw_fastrtps writes ahead of every message)
ENCAPSULATION = b"\x00\x01\x00\x00"

_PAD = b"\x00" * 8


class CdrWriter:
    """Appends little-endian CDR; :meth:`bytes` is the message with its encapsulation header."""

    def __init__(self) -> None:
        self._parts: list[bytes] = [ENCAPSULATION]
        self._n = 0                                    # bytes written after the encapsulation header

    def _align(self, size: int) -> None:
        pad = -self._n % size
        if pad:
            self._parts.append(_PAD[:pad])
            self._n += pad

    def _raw(self, b: bytes) -> None:
        self._parts.append(b)
        self._n += len(b)

    @property
    def offset(self) -> int:
        """Bytes written so far after the encapsulation header (what alignment counts from)."""
        return self._n

    def raw(self, b: bytes, align: int = 1) -> None:
        """Bytes already in CDR (e.g. a structured numpy array's), after aligning to ``align``."""
        self._align(align)
        self._raw(b)

    def pack(self, fmt: str, *values, align: int) -> None:
        """``struct`` format ``fmt`` (little endian, no padding of its own) aligned to ``align``."""
        self._align(align)
        self._raw(struct.pack("<" + fmt, *values))

    def uint32(self, v: int) -> None:
        self.pack("I", v, align=4)

    def string(self, s: str) -> None:
        b = s.encode("utf-8")
        self.uint32(len(b) + 1)
        self._raw(b + b"\x00")

    def array(self, a: np.ndarray, dtype: str) -> None:
        """The elements of ``a`` as ``dtype`` (e.g. '<f8'), C order, aligned to its item size (nothing when empty)."""
        a = np.ascontiguousarray(a, dtype=np.dtype(dtype))
        if a.size:
            self._align(min(a.itemsize, 8))
            self._raw(a.tobytes())

    def sequence(self, a: np.ndarray, dtype: str, per_element: int = 1) -> None:
        """A sequence of len(a) // ``per_element`` elements of ``per_element`` ``dtype`` values each
        (e.g. (N, 3) float64 as N geometry_msgs/Point: per_element 3)."""
        a = np.asarray(a)
        self.uint32(a.size // per_element)
        self.array(a, dtype)

    def bytes(self) -> bytes:
        return b"".join(self._parts)


def write_header(w: CdrWriter, stamp: Time, frame_id: str) -> None:
    """std_msgs/Header: stamp (int32 sec, uint32 nanosec), frame_id."""
    w.pack("iI", int(stamp.sec), int(stamp.nanosec), align=4)
    w.string(frame_id)


def write_marker(w: CdrWriter, stamp: Time, frame_id: str, ns: str, marker_id: int, kind: int, action: int,
                 position: Sequence[float] = (0.0, 0.0, 0.0), orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                 scale: Sequence[float] = (0.0, 0.0, 0.0), color: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 points: Optional[np.ndarray] = None, text: str = "") -> None:
    """visualization_msgs/Marker; ``orientation`` xyzw, ``color`` rgba, ``points`` (N, 3) or None;
    lifetime 0 (forever), no per-point colours, texture, UVs or mesh file."""
    write_header(w, stamp, frame_id)
    w.string(ns)
    w.pack("iii", int(marker_id), int(kind), int(action), align=4)
    w.pack("10d", *(float(v) for v in (*position, *orientation, *scale)), align=8)   # pose, scale
    w.pack("4f", *(float(v) for v in color), align=4)
    w.pack("iI?", 0, 0, False, align=4)                                          # lifetime, frame_locked
    w.sequence(np.zeros((0, 3)) if points is None else points, "<f8", per_element=3)
    w.raw(_MARKER_MIDDLE, align=4)                                               # colors .. uv_coordinates
    w.string(text)
    w.raw(_MARKER_END, align=4)                                                  # mesh_resource .. the end


def _constant(write: Callable[[CdrWriter], None]) -> bytes:
    """The CDR that ``write`` appends from a 4-aligned offset: the same bytes wherever it starts
    4-aligned, as long as it writes nothing 8-aligned."""
    w = CdrWriter()
    write(w)
    return w.bytes()[len(ENCAPSULATION):]


def _empty_marker_middle(w: CdrWriter) -> None:
    """Marker.colors (none), texture_resource, texture (header, format, data) and uv_coordinates (none), empty."""
    w.uint32(0)
    w.string("")
    w.pack("iI", 0, 0, align=4)
    w.string("")
    w.string("")
    w.uint32(0)
    w.uint32(0)


def _empty_marker_end(w: CdrWriter) -> None:
    """Marker.mesh_resource, mesh_file (filename, data) empty, mesh_use_embedded_materials false."""
    w.string("")
    w.string("")
    w.uint32(0)
    w.pack("?", False, align=1)


_MARKER_MIDDLE = _constant(_empty_marker_middle)
_MARKER_END = _constant(_empty_marker_end)


def marker_array(count: int) -> CdrWriter:
    """A writer for a visualization_msgs/MarkerArray of ``count`` markers (write them next)."""
    w = CdrWriter()
    w.uint32(count)
    return w


def stamp_ns(stamp: Time) -> int:
    """A builtin_interfaces/Time as int ns since the epoch."""
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def _record_dtype(phase: int, fields: Sequence[tuple[str, object, int, int]]) -> np.dtype:
    """A message of fixed-size ``fields`` (name, numpy format, bytes, CDR alignment) as a structured
    dtype, for a message starting ``phase`` bytes past an 8-byte boundary (the padding before an
    8-aligned member depends on it)."""
    names, formats, offsets = [], [], []
    at = 0
    for name, fmt, size, align in fields:
        at += -(phase + at) % align
        names.append(name)
        formats.append(fmt)
        offsets.append(at)
        at += size
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": at})


def _write_records(w: CdrWriter, n: int, dtype_of: Callable[[int], np.dtype],
                   fill: Callable[[np.ndarray], None]) -> None:
    """``n`` messages of one kind one after the other (a sequence's elements), starting 4-aligned.

    Each starts 0 or 4 bytes past an 8-byte boundary, which fixes its layout
    (``dtype_of(phase)``): the n messages are filled (``fill(rows)``) into one structured array per
    start the sequence needs, and each run of messages with the same start is copied from its
    array as one block (a Path: its first pose, then the rest; BodyFrames: one or two runs)."""
    if n == 0:
        return
    w.raw(b"", align=4)
    sizes = {phase: dtype_of(phase).itemsize for phase in (0, 4)}
    starts = [w.offset]                                              # each message's offset
    for _ in range(n - 1):
        starts.append(starts[-1] + sizes[starts[-1] % 8])
    layouts = {}
    for phase in sorted({at % 8 for at in starts}):
        rows = np.zeros(n, dtype_of(phase))
        fill(rows)
        layouts[phase] = rows.tobytes()
    phases = np.asarray(starts) % 8
    edges = np.concatenate([[0], np.flatnonzero(np.diff(phases)) + 1, [n]])
    for i, j in zip(edges[:-1], edges[1:]):                          # each run of messages with one start: a block
        size = sizes[int(phases[i])]
        w.raw(layouts[int(phases[i])][i * size:j * size])


def _stamp_fields(frame_id: bytes) -> list[tuple[str, object, int, int]]:
    """std_msgs/Header: stamp and frame_id (length, bytes, NUL)."""
    return [("sec", "<i4", 4, 4), ("nanosec", "<u4", 4, 4), ("frame_id_length", "<u4", 4, 4),
            ("frame_id", f"S{len(frame_id) + 1}", len(frame_id) + 1, 1)]


@functools.lru_cache(maxsize=64)
def _pose_stamped_dtype(phase: int, frame_id: bytes) -> np.dtype:
    """One geometry_msgs/PoseStamped: header, 7 float64 (position, xyzw)."""
    return _record_dtype(phase, _stamp_fields(frame_id) + [("pose", ("<f8", 7), 56, 8)])


def _fill_stamps(rows: np.ndarray, ns: np.ndarray, frame_id: bytes) -> None:
    rows["sec"], rows["nanosec"] = ns // 10**9, ns % 10**9
    rows["frame_id_length"], rows["frame_id"] = len(frame_id) + 1, frame_id


def path_bytes(stamp: Time, frame_id: str, positions: np.ndarray, quaternions: np.ndarray,
               pose_ns: np.ndarray) -> bytes:
    """nav_msgs/Path of K PoseStamped: ``positions`` (K, 3), ``quaternions`` (K, 4) xyzw, each pose
    stamped ``pose_ns`` (K,) int64 ns since the epoch (the poses as structured arrays:
    :func:`_write_records`)."""
    w = CdrWriter()
    write_header(w, stamp, frame_id)
    pose = np.concatenate([np.asarray(positions, np.float64).reshape(-1, 3),
                           np.asarray(quaternions, np.float64).reshape(-1, 4)], 1)   # (K, 7)
    ns = np.asarray(pose_ns, np.int64).reshape(-1)
    name = frame_id.encode("utf-8")
    w.uint32(len(pose))

    def fill(rows: np.ndarray) -> None:
        _fill_stamps(rows, ns, name)
        rows["pose"] = pose
    _write_records(w, len(pose), lambda phase: _pose_stamped_dtype(phase, name), fill)
    return w.bytes()


@dataclass(frozen=True)
class BodyFrameFields:
    """The fields of T ``demos_ros/BodyFrame`` messages of one body, as arrays (T frames)."""

    stamp_ns: np.ndarray          # (T,) int64 ns since the epoch
    frame_index: np.ndarray       # (T,) int
    betas: np.ndarray             # (10,) β
    t: np.ndarray                 # (T, 3) root position
    q_xyzw: np.ndarray            # (T, 4) root orientation, ROS order
    r6: np.ndarray                # (T, 6) the same rotation, 6-D
    axis_angle: np.ndarray        # (T, 3)
    latent: np.ndarray            # (T, 32) θp
    body_pose: np.ndarray         # (T, 63)
    hand_pca: np.ndarray          # (T, 2, 12) left, right
    hand_pose: np.ndarray         # (T, 2, 45) left, right
    joints: Optional[np.ndarray]  # (T, 165) or None (an empty sequence)
    state: np.ndarray             # (T,) BodyFrame.STATE_*
    phase: np.ndarray             # (T,)
    phase_step: np.ndarray        # (T,) ω


#: float32 values between root_pose and joints: 6-D, axis-angle, latent, body pose, 2 × 12 PCA, 2 × 45 hand pose
_FLOATS = 6 + 3 + 32 + 63 + 2 * 12 + 2 * 45


@functools.lru_cache(maxsize=64)
def _body_frame_dtype(phase: int, frame_id: bytes, body_id: bytes, n_joints: int) -> np.dtype:
    """One demos_ros/BodyFrame: every field has a fixed size once the two strings and the joints'
    count are known."""
    return _record_dtype(phase, _stamp_fields(frame_id) + [
        ("body_id_length", "<u4", 4, 4), ("body_id", f"S{len(body_id) + 1}", len(body_id) + 1, 1),
        ("frame_index", "<u4", 4, 4), ("betas", ("<f4", 10), 40, 4),
        ("pose", ("<f8", 7), 56, 8),                                 # root_pose: position, xyzw
        ("floats", ("<f4", _FLOATS), 4 * _FLOATS, 4),                # r6 … right_hand_pose
        ("joints_length", "<u4", 4, 4)]
        + ([("joints", ("<f4", n_joints), 4 * n_joints, 4)] if n_joints else [])
        + [("state", "u1", 1, 1), ("phase", "<f4", 4, 4), ("phase_step", "<f4", 4, 4)])


def write_body_frames(w: CdrWriter, f: BodyFrameFields, frame_id: str, body_id: str) -> None:
    """T BodyFrame messages one after the other (a Motion's ``frames`` after their count, or one
    message), written as structured arrays (:func:`_write_records`), not field by field."""
    T = len(f.stamp_ns)
    ns = np.asarray(f.stamp_ns, np.int64).reshape(T)
    fid, bid = frame_id.encode("utf-8"), body_id.encode("utf-8")
    joints = None if f.joints is None else np.asarray(f.joints, np.float32).reshape(T, -1)
    n_joints = 0 if joints is None else joints.shape[1]

    def fill(rows: np.ndarray) -> None:
        _fill_stamps(rows, ns, fid)
        rows["body_id_length"], rows["body_id"] = len(bid) + 1, bid
        rows["frame_index"] = np.asarray(f.frame_index).reshape(T)
        rows["betas"] = np.asarray(f.betas, np.float32).reshape(10)
        rows["pose"][:, :3] = np.asarray(f.t, np.float64).reshape(T, 3)
        rows["pose"][:, 3:] = np.asarray(f.q_xyzw, np.float64).reshape(T, 4)
        col = 0
        for a in (f.r6, f.axis_angle, f.latent, f.body_pose, f.hand_pca[:, 0], f.hand_pca[:, 1],
                  f.hand_pose[:, 0], f.hand_pose[:, 1]):
            a = np.asarray(a, np.float32).reshape(T, -1)
            rows["floats"][:, col:col + a.shape[1]] = a
            col += a.shape[1]
        rows["joints_length"] = n_joints
        if n_joints:
            rows["joints"] = joints
        rows["state"] = np.asarray(f.state).reshape(T)
        rows["phase"] = np.asarray(f.phase, np.float32).reshape(T)
        rows["phase_step"] = np.asarray(f.phase_step, np.float32).reshape(T)
    _write_records(w, T, lambda phase: _body_frame_dtype(phase, fid, bid, n_joints), fill)


def body_frame_bytes(f: BodyFrameFields, frame_id: str, body_id: str) -> bytes:
    """One serialised BodyFrame (``f`` holds one frame)."""
    w = CdrWriter()
    write_body_frames(w, f, frame_id, body_id)
    return w.bytes()


def motion_bytes(stamp: Time, frame_id: str, body_id: str, kind: int, frame_rate: float, f: BodyFrameFields,
                 goal_t: np.ndarray, goal_q_xyzw: np.ndarray, goal_state: int) -> bytes:
    """A serialised ``demos_ros/Motion`` of the T frames in ``f``."""
    w = CdrWriter()
    write_header(w, stamp, frame_id)
    w.string(body_id)
    w.pack("B", int(kind), align=1)
    w.pack("f", float(frame_rate), align=4)
    w.uint32(len(f.stamp_ns))
    write_body_frames(w, f, frame_id, body_id)
    w.array(np.concatenate([np.asarray(goal_t, np.float64).reshape(3), np.asarray(goal_q_xyzw, np.float64)]), "<f8")
    w.pack("B", int(goal_state), align=1)
    return w.bytes()
