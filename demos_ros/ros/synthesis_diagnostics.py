"""What the synthesis node reports on ``diagnostics``: its tick statistics and one status per body.

:class:`TickStats` keeps the last ``window`` ticks (start time on the node's
clock, duration on the steady clock) and gives the achieved rate, the tick
time percentiles and the ticks missed (a period longer than 1.5 nominal
periods counts the periods it skipped).  :func:`diagnostics_msg` builds the
``diagnostic_msgs/DiagnosticArray``: status ``<node>: synthesis`` (rate
achieved, tick time, cloud age and counts, failures) and one status
``<node>: <body id>`` per body (state, goal status, goal, position, last event).

Keys of ``<node>: synthesis``: ``rate_hz_target``, ``rate_hz_achieved``, ``tick_ms_p50``,
``tick_ms_p99``, ``tick_ms_max`` (over the last 300 ticks), ``ticks``, ``missed_ticks``,
``cloud_age_s`` (node clock since the scene in use arrived; -1 before the first),
``clouds_received``, ``clouds_superseded`` (replaced before they were prepared),
``clouds_rejected``, ``clouds_prepared``, ``step_failures``, ``goals_received``,
``goals_ignored`` and, once there is a scene, ``cloud_points``, ``cloud_prepare_ms`` (arrival to
ready), ``cloud_frame``, ``cloud_to_tick_ms_p50`` / ``_p99`` (header stamp to the tick that swaps
the cloud in).  Level WARN while waiting for a cloud, when the cloud is older than
``cloud_timeout_s`` or the rate is below 95 % of the target.  Keys of ``<node>: <body id>``:
``state``, ``goal_status`` (NONE, ACTIVE, REACHED, REFUSED), ``goal`` and ``position`` ("x y z"),
``goals_reached``, ``goals_refused``, ``last_event``.

:class:`GcPauses` times the Python garbage collector's passes in the node's process (a pass
stops every thread): ``gc_collections``, ``gc_pause_ms_max`` (the longest) and
``gc_pause_ms_total``, counted since the node froze its start-up heap, go into
``<node>: synthesis``, so that a stalled timer can be told from a collection.
"""
from __future__ import annotations

import gc
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.synthesiser import SynthesisFrame

__all__ = ["TickStats", "GcPauses", "BodyReport", "NodeReport", "diagnostics_msg"]


class TickStats:
    """Rolling tick statistics (see the module docstring)."""

    def __init__(self, rate_hz: float, window: int = 300) -> None:
        self.rate_hz = float(rate_hz)
        self._starts: deque[float] = deque(maxlen=window)      # s, node clock
        self._durations: deque[float] = deque(maxlen=window)   # s, steady clock
        self.ticks = 0
        self.missed = 0

    def add(self, start: float, duration: float) -> None:
        if self._starts and start < self._starts[-1]:     # the clock went back (a bag played again): start over
            self._starts.clear()
            self._durations.clear()
        if self._starts:
            period = start - self._starts[-1]
            nominal = 1.0 / self.rate_hz
            if period > 1.5 * nominal:
                self.missed += int(round(period / nominal)) - 1
        self._starts.append(start)
        self._durations.append(duration)
        self.ticks += 1

    def achieved_hz(self) -> float:
        """Ticks per second over the window (0 before two ticks)."""
        if len(self._starts) < 2 or self._starts[-1] <= self._starts[0]:
            return 0.0
        return (len(self._starts) - 1) / (self._starts[-1] - self._starts[0])

    def tick_ms(self) -> dict[str, float]:
        """p50, p99 and max tick time (ms) over the window."""
        if not self._durations:
            return {"p50": 0.0, "p99": 0.0, "max": 0.0}
        d = np.asarray(self._durations) * 1e3
        return {"p50": float(np.percentile(d, 50)), "p99": float(np.percentile(d, 99)), "max": float(d.max())}


class GcPauses:
    """The garbage collector's passes timed through ``gc.callbacks`` until :meth:`close`."""

    def __init__(self) -> None:
        self.collections, self.max_s, self.total_s = 0, 0.0, 0.0
        self._t0 = 0.0
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        dt = time.perf_counter() - self._t0
        self.collections += 1
        self.total_s += dt
        self.max_s = max(self.max_s, dt)

    def reset(self) -> None:
        """Start counting again (after a deliberate full collection, e.g. before ``gc.freeze``)."""
        self.collections, self.max_s, self.total_s = 0, 0.0, 0.0

    def values(self) -> dict[str, str]:
        return {"gc_collections": str(self.collections), "gc_pause_ms_max": f"{self.max_s * 1e3:.2f}",
                "gc_pause_ms_total": f"{self.total_s * 1e3:.1f}"}

    def close(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)


@dataclass
class BodyReport:
    """What the node knows of one body between two diagnostics messages."""

    last_event: str = ""
    goals_reached: int = 0
    goals_refused: int = 0


@dataclass
class NodeReport:
    """The node-wide values of one diagnostics message."""

    stats: TickStats
    cloud_age_s: Optional[float]          # None before the first cloud
    counts: Mapping[str, int]             # clouds received / superseded / rejected / prepared, step failures...
    waiting_for: str = ""                 # non-empty while the node has no scene yet
    extra: Mapping[str, str] = field(default_factory=dict)


def _kv(values: Mapping[str, object]) -> list[KeyValue]:
    return [KeyValue(key=k, value=f"{v:.4g}" if isinstance(v, float) else str(v)) for k, v in values.items()]


def diagnostics_msg(header: Header, node_name: str, report: NodeReport, frame: Optional[SynthesisFrame],
                    body_ids: Sequence[str], bodies: Sequence[BodyReport], cloud_timeout_s: float) -> DiagnosticArray:
    """The DiagnosticArray of the node (see the module docstring)."""
    s = report.stats
    ms = s.tick_ms()
    hz = s.achieved_hz()
    main = DiagnosticStatus(name=f"{node_name}: synthesis", hardware_id=node_name)
    problems = []
    if report.waiting_for:
        problems.append(f"waiting for {report.waiting_for}")
    if report.cloud_age_s is not None and report.cloud_age_s > cloud_timeout_s:
        problems.append(f"last cloud {report.cloud_age_s:.1f} s old (publisher gone?); using it")
    if hz and hz < 0.95 * s.rate_hz:
        problems.append(f"rate {hz:.1f} Hz below {s.rate_hz:g} Hz")
    main.level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
    main.message = "; ".join(problems) or f"{hz:.1f} Hz, tick p99 {ms['p99']:.1f} ms"
    main.values = _kv({"rate_hz_target": s.rate_hz, "rate_hz_achieved": hz, "tick_ms_p50": ms["p50"],
                       "tick_ms_p99": ms["p99"], "tick_ms_max": ms["max"], "ticks": s.ticks,
                       "missed_ticks": s.missed,
                       "cloud_age_s": -1.0 if report.cloud_age_s is None else report.cloud_age_s,
                       **report.counts, **report.extra})
    out = DiagnosticArray(header=header, status=[main])
    for b, body_id in enumerate(body_ids):
        st = DiagnosticStatus(name=f"{node_name}: {body_id}", hardware_id=node_name)
        if frame is None or b >= len(frame.goal_status):
            st.level, st.message = DiagnosticStatus.WARN, "not synthesised yet"
            out.status.append(st)
            continue
        goal = frame.goal_status[b]
        state = AnchorState(int(frame.state[b])).name
        st.level = DiagnosticStatus.WARN if goal.name == "REFUSED" else DiagnosticStatus.OK
        st.message = f"{state.lower()}, goal {goal.name.lower()}"
        st.values = _kv({"state": state, "goal_status": goal.name,
                         "goal": " ".join(f"{v:.3f}" for v in frame.goal_t[b]),
                         "position": " ".join(f"{v:.3f}" for v in frame.t[b]),
                         "goals_reached": bodies[b].goals_reached, "goals_refused": bodies[b].goals_refused,
                         "last_event": bodies[b].last_event})
        out.status.append(st)
    return out
