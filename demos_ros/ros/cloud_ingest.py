"""Scene clouds prepared for the synthesiser in a worker thread: latest wins, the timer never waits.

A node hands every received PointCloud2 to :meth:`CloudIngest.submit` (cheap:
it only replaces the pending message); one worker thread reads the newest
pending message (:func:`~demos_ros.ros.pointcloud2.read_points`, any
layout), moves it into the world frame (:class:`~demos_ros.ros.frames.FrameMap`),
thins a cloud of more than ``max_points`` points by a stride, and calls
``prepare`` (``Synthesiser.prepare_scene``: perception index and elevation
graph).  The node's timer takes the newest result with :meth:`take` before a
tick and swaps it in.  A message superseded before the worker got to it is
counted (``superseded``), never queued; a message that cannot be used (bad
layout, unknown frame, no finite point) is passed to ``report`` with its
cause and dropped, and the previous scene stays.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Optional

import numpy as np

from demos_ros.core.synthesis.synthesiser import PreparedScene
from demos_ros.ros.frames import FrameError, FrameMap
from demos_ros.ros.pointcloud2 import PointCloudFormatError, read_points

__all__ = ["IngestedCloud", "CloudIngest"]

#: ``report(cause, text)``: a cloud was dropped; ``cause`` keys log throttling.
Report = Callable[[Hashable, str], None]


@dataclass(frozen=True)
class IngestedCloud:
    """A cloud ready for the synthesiser."""

    prepared: PreparedScene
    points: np.ndarray        # (N, 3) float32 world-frame points (what a reset places bodies in)
    frame_id: str             # the message's frame
    received: float           # s, node clock when the message arrived
    stamp: float              # s, the message's header stamp
    prepare_s: float          # s from arrival to ready (waiting + reading + preparing)
    received_points: int      # points in the message (before dropping non-finite ones and thinning)


class CloudIngest:
    """The worker thread and its two slots (pending message, ready result); see the module docstring."""

    def __init__(self, prepare: Callable[[np.ndarray, np.ndarray], PreparedScene], frames: FrameMap,
                 max_points: int, report: Report, nice: int = 0) -> None:
        self._prepare, self._frames, self._report = prepare, frames, report
        self.max_points = int(max_points)
        self._nice = int(nice)
        self._cv = threading.Condition()
        self._pending: Optional[tuple[Any, float, float, np.ndarray]] = None   # msg, received, t0, centre
        self._ready: Optional[IngestedCloud] = None
        self._closed = False
        self.received = self.superseded = self.rejected = self.prepared = 0
        self._thread = threading.Thread(target=self._run, name="cloud_ingest", daemon=True)
        self._thread.start()

    def submit(self, msg: Any, received: float, centre: np.ndarray) -> None:
        """Queue ``msg`` (a PointCloud2) for preparation around ``centre`` (3,), replacing any pending one."""
        with self._cv:
            self.received += 1
            if self._pending is not None:
                self.superseded += 1
            self._pending = (msg, received, time.perf_counter(), np.asarray(centre, np.float64))
            self._cv.notify()

    def take(self) -> Optional[IngestedCloud]:
        """The newest prepared cloud since the last call, or None."""
        with self._cv:
            out, self._ready = self._ready, None
            return out

    @property
    def busy(self) -> bool:
        with self._cv:
            return self._pending is not None

    def close(self, timeout: float = 5.0) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify()
        self._thread.join(timeout)

    def _run(self) -> None:
        if self._nice > 0 and hasattr(os, "setpriority"):       # Linux: a thread's own niceness, the timer's stays
            tid = threading.get_native_id()
            os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + self._nice))
        while True:
            with self._cv:
                while self._pending is None and not self._closed:
                    self._cv.wait()
                if self._closed:
                    return
                msg, received, t0, centre = self._pending
                self._pending = None
            result = self._ingest(msg, received, t0, centre)
            with self._cv:
                if result is None:
                    self.rejected += 1
                else:
                    self.prepared += 1
                    self._ready = result

    def _ingest(self, msg: Any, received: float, t0: float, centre: np.ndarray) -> Optional[IngestedCloud]:
        frame = str(msg.header.frame_id)
        try:
            tf = self._frames.to_world(frame)
            cloud = read_points(msg)
            n = int(msg.height) * int(msg.width)
            if len(cloud) == 0:
                self._report(("cloud", "empty"), f"dropped a cloud with no finite point ({n} points in the "
                             "message); keeping the previous scene")
                return None
            xyz = cloud.xyz()                                                  # (N, 3) float32 copy
            if len(xyz) > self.max_points:
                stride = -(-len(xyz) // self.max_points)
                xyz = xyz[::stride]
                self._report(("cloud", "thinned"), f"a cloud of {len(cloud)} points was thinned by {stride} to "
                             f"{len(xyz)} (max_cloud_points = {self.max_points})")
            if tf is not None:
                xyz = tf.apply(xyz)
            prepared = self._prepare(xyz, centre)
        except FrameError as exc:
            self._report(("cloud", "frame", frame), f"skipped a cloud: {exc}")
            return None
        except PointCloudFormatError as exc:
            self._report(("cloud", "layout", exc.field), f"dropped a malformed cloud: {exc}; keeping the previous "
                         "scene. Fix the publisher's PointCloud2 layout.")
            return None
        except Exception as exc:  # noqa: BLE001 - any failure on one cloud is that cloud's fault
            if self._closed:        # shutting down: the preparation process is stopped under the cloud
                return None
            self._report(("cloud", type(exc).__name__), f"dropped a cloud that could not be prepared "
                         f"({type(exc).__name__}: {exc}); keeping the previous scene")
            return None
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        return IngestedCloud(prepared, xyz, frame, received, stamp, time.perf_counter() - t0, n)
