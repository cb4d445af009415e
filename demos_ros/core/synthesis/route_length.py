"""A length limit on RouteNet's route before PoseNet reads it (beyond the paper).

    t_lim = limit_route_length(t_hat, max_len)        # (B, K, 3) body frame, origin = pelvis at T
    max_len = route_length_limits(...)                 # (B,) m: the loop's speed limit and its goals

The route t̂_{1:k} starts at the current pelvis (the body frame's origin).  Where its horizontal
length L = Σ_i ‖xy_i − xy_{i−1}‖ (xy_0 = the origin) exceeds ``max_len``, x and y are scaled
about the origin by max_len / L: the same path shape and timing, walked slower; z and the
orientations are left as they are.  PoseNet is conditioned on the limited route, so its phase
steps ω̂ and poses follow the slower walk.  Two limits (:func:`route_length_limits`, the smaller
one counts):

* **Speed** (``loop.max_speed``): L ≤ max_speed · k / FPS.  The training windows walk 1.08 m/s
  at p95 and 1.35 m/s at p99 (mean speed over a window, the 3 565 training samples of the
  shipped set), and PoseNet's swing feet stay within 19 cm per frame on test windows; in the
  online loop RouteNet's routes ran at 1.2-1.6 m/s and PoseNet's hypotheses then held
  swing-foot steps of 23-47 cm per frame.
* **Goal** (``loop.route_to_goal``): a body walking to a floor goal gets L ≤ its horizontal
  distance to the goal + ``goal_tolerance`` (it arrives at walking pace, then slows down), and
  a body that has reached its goal (``on_goal: stop``) L ≤ its distance to it.  The networks
  are shown a near goal farther ahead (``goal.approach_distance``) and keep walking through
  it: without this limit 8 of the 11 bodies that reached their goal in ``bench/dynamic.py`` (2
  seeds) ended 0.5-1.2 m from it.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
import torch

from demos_ros.core.constants import FPS

__all__ = ["limit_route_length", "route_length_limits"]


def limit_route_length(t: torch.Tensor, max_len: Optional[torch.Tensor]) -> torch.Tensor:
    """``t (B, K, 3)`` route positions (body frame, origin at the current pelvis) -> the same with
    x, y scaled so that the horizontal length is at most ``max_len (B,)`` m (inf: no limit)."""
    if max_len is None:
        return t
    xy = t[..., :2]                                                              # (B, K, 2)
    steps = torch.diff(xy, dim=1, prepend=torch.zeros_like(xy[:, :1]))           # (B, K, 2)
    length = steps.norm(dim=-1).sum(dim=1)                                       # (B,) L, m
    scale = torch.clamp(max_len.to(t.dtype) / length.clamp_min(1e-9), max=1.0)  # (B,) <= 1
    return torch.cat([xy * scale[:, None, None], t[..., 2:]], dim=-1)


def route_length_limits(batch: int, horizon: int, max_speed: Optional[float], body_xy: np.ndarray,
                        goal_xy: np.ndarray, walking: np.ndarray, reached: np.ndarray, tolerance: float,
                        fps: float = FPS) -> np.ndarray:
    """(B,) m: the longest route each body may be given -- ``max_speed`` m/s over ``horizon``
    frames (None: no speed limit), the distance from ``body_xy (B, 2)`` to ``goal_xy (B, 2)`` plus
    ``tolerance`` for ``walking`` (B,) bodies, that distance for ``reached`` (B,) ones; inf where
    nothing limits."""
    out = np.full(batch, np.inf)
    if max_speed is not None:
        out[:] = max_speed * horizon / fps
    d = np.linalg.norm(np.asarray(goal_xy, np.float64) - np.asarray(body_xy, np.float64), axis=1)   # (B,)
    walking, reached = np.asarray(walking, bool), np.asarray(reached, bool)
    out = np.where(walking, np.minimum(out, d + tolerance), out)
    return np.where(reached, np.minimum(out, d), out)
