"""Real-time scheduling of the node's timer thread (Linux ``SCHED_FIFO``), as ROS 2 real-time nodes do.

Under the default policy a tick that is due waits whenever the machine's cores are busy with
other processes (the cloud publisher, the node's own cloud preparation, a recorder); at a
``SCHED_FIFO`` priority the thread that runs the timer preempts every normal thread the moment
it wakes.  Only the calling thread changes: threads and processes started before (the DDS
threads, the cloud worker, the preparation process) keep the normal policy, so the cloud
preparation cannot take the timer's core, and a process it starts later gets the normal policy
(``SCHED_RESET_ON_FORK``).  It needs ``CAP_SYS_NICE`` or an ``rtprio`` limit
(``ulimit -r``); without either the node says so and runs at the normal policy.
"""
from __future__ import annotations

import os

__all__ = ["RealtimeError", "use_fifo", "policy_text"]


class RealtimeError(OSError):
    """The thread could not be given the requested real-time priority (the message says how to allow it)."""


def use_fifo(priority: int) -> None:
    """Run the calling thread at ``SCHED_FIFO`` ``priority`` (1-99; 0: leave it as it is)."""
    if priority <= 0:
        return
    if not hasattr(os, "sched_setscheduler"):
        raise RealtimeError("real-time scheduling needs Linux (os.sched_setscheduler)")
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    if priority > top:
        raise RealtimeError(f"SCHED_FIFO priorities go up to {top}, got {priority}")
    try:
        # SCHED_RESET_ON_FORK: a process the thread starts (a subprocess, a launch) gets the normal policy
        os.sched_setscheduler(0, os.SCHED_FIFO | getattr(os, "SCHED_RESET_ON_FORK", 0), os.sched_param(priority))
    except PermissionError as exc:
        raise RealtimeError(
            f"cannot run the timer thread at SCHED_FIFO priority {priority} ({exc.strerror}): allow it with an "
            f"rtprio limit of at least {priority} for the user (ulimit -r; e.g. '@realtime - rtprio 98' in "
            f"/etc/security/limits.conf) or CAP_SYS_NICE") from exc


def policy_text() -> str:
    """The calling thread's policy, e.g. 'SCHED_FIFO 50' or 'SCHED_OTHER'."""
    if not hasattr(os, "sched_getscheduler"):
        return "unknown"
    policy = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
    if policy == os.SCHED_FIFO:
        return f"SCHED_FIFO {os.sched_getparam(0).sched_priority}"
    return {os.SCHED_OTHER: "SCHED_OTHER", getattr(os, "SCHED_RR", -1): "SCHED_RR",
            getattr(os, "SCHED_BATCH", -1): "SCHED_BATCH", getattr(os, "SCHED_IDLE", -1): "SCHED_IDLE"}.get(
        policy, str(policy))
