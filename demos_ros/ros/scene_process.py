"""Scene clouds prepared in a child process, so the preparation neither holds the node's GIL nor its core.

:class:`ScenePreparer` is a callable ``(points (N, 3), centre (3,)) -> PreparedScene`` with the
signature :class:`~demos_ros.ros.cloud_ingest.CloudIngest` takes: it sends the points to one
child process (``multiprocessing`` *spawn*: a fresh interpreter, nothing of the node's DDS
threads is copied), which runs :func:`demos_ros.core.synthesis.synthesiser.prepare_scene` with
the node's synthesis config and sends the prepared scene back.  The caller (the ingestion
thread) waits in ``recv`` without the GIL.  An error in the child comes back as the exception
it raised; a child that died is started again on the next call (the call that saw it die raises
:class:`ScenePreparerError`).  ``nice`` lowers the child's CPU priority.  The child ignores
SIGINT (a Ctrl-C reaches the whole process group): it ends when the node closes it or exits.
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from typing import Optional

import numpy as np

from demos_ros.core import grid_kernels, point_kernels
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.synthesiser import PreparedScene, prepare_scene

__all__ = ["ScenePreparerError", "ScenePreparer"]


class ScenePreparerError(RuntimeError):
    """The preparation process died or could not be started; it is restarted on the next cloud."""


def _serve(conn, cfg: SynthesisConfig, nice: int) -> None:
    """The child's loop: (points, centre) in, ("ok", PreparedScene) or ("error", exception) out."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C reaches the process group: the parent stops us
    if nice > 0:
        os.nice(nice)
    point_kernels.warm_up()                          # compiled (or loaded from their cache) before the first cloud
    grid_kernels.warm_up()
    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        points, centre = job
        try:
            conn.send(("ok", prepare_scene(points, centre, cfg)))
        except Exception as exc:  # noqa: BLE001 - the parent reports whatever one cloud raised
            conn.send(("error", exc))


class ScenePreparer:
    """One child process preparing clouds (see the module docstring)."""

    def __init__(self, cfg: SynthesisConfig, nice: int = 0) -> None:
        self._cfg, self._nice = cfg, int(nice)
        self._ctx = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._proc: Optional[multiprocessing.process.BaseProcess] = None
        self._conn = None

    def _start(self) -> None:
        parent, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_serve, args=(child, self._cfg, self._nice), daemon=True,
                                       name="scene_preparer")
        self._proc.start()
        child.close()
        self._conn = parent

    def __call__(self, points: np.ndarray, centre: np.ndarray) -> PreparedScene:
        with self._lock:
            if self._proc is None or not self._proc.is_alive():
                self._start()
            try:
                self._conn.send((np.ascontiguousarray(points, np.float32), np.asarray(centre, np.float64)))
                kind, payload = self._conn.recv()
            except (EOFError, OSError, BrokenPipeError) as exc:
                self._proc = None
                raise ScenePreparerError(f"the scene preparation process stopped ({type(exc).__name__}); "
                                         "it is started again for the next cloud") from exc
        if kind == "error":
            raise payload
        return payload

    def close(self) -> None:
        with self._lock:
            if self._proc is not None and self._proc.is_alive():
                try:
                    self._conn.send(None)
                except (OSError, BrokenPipeError):
                    pass
                self._proc.join(5.0)
                if self._proc.is_alive():
                    self._proc.terminate()
            self._proc = None
