"""Floor grounding of stance feet: the vertical drift the networks' loop accumulates, taken out.

In training every hypothesis starts from a recorded body; in the loop it starts from the last
executed frame, so a small bias of RouteNet's vertical prediction (a few mm per frame) adds
up tick after tick and the body rises off (or sinks into) the floor, and the paper's
no-skating (:mod:`.no_skating`) only slows it: it anchors a part to where it *was*.  This step,
beyond the paper, anchors the stance feet to where the floor *is*: while the execution
frame's state has feet anchored (IDLE: both, LOCOMOTION: the stance foot by phase), the mean
height of those foot joints is pulled ``kappa`` of the way to the perceived surface under
them (:meth:`ElevationGraph.height_at`) plus the body's standing foot-joint height; the whole
latent buffer moves by that vertical offset.  Nothing happens while sitting or lying, off the
graph or on unknown ground.  Cost: tens of µs (B <= 8).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core import rotations
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.elevation_graph import ElevationGraph
from demos_ros.core.synthesis.no_skating import anchor_code, anchor_weights

__all__ = ["GroundingConfig", "anchor_on_floor", "floor_offset", "upright_rotation"]


@dataclass(frozen=True)
class GroundingConfig:
    """Settings of the floor grounding (not in the paper)."""

    enabled: bool = True     # ground stance feet on the perceived floor each tick
    kappa: float = 0.6       # share of the gap to the floor closed per tick (as no-skating's κ)
    max_gap: float = 0.25    # m, a larger gap between the stance feet and the surface under them means that surface
    # is not their floor (a seat >= 0.3 m, a table top or lintel above them): no grounding then (unlimited, the pull
    # lifted walkers 1.1 m in one tick under a table's cell)
    upright_kappa: float = 0.0   # share of a standing or walking body's root tilt taken out per tick (0: off, as
    # the paper; config/synthesis.yaml ships 0.3: without it the lean grows to 30-50° in 12 s of the loop and the
    # pre-Step-9 RouteNet's 2-s routes shrank from ~1.9 m to ~0.5 m as it did)

    def __post_init__(self) -> None:
        for name in ("kappa", "upright_kappa"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0.0 <= v <= 1.0):
                raise ValueError(f"GroundingConfig.{name} must lie in [0, 1], got {v!r}")
        if not (np.isfinite(self.max_gap) and self.max_gap > 0):
            raise ValueError(f"GroundingConfig.max_gap must be > 0 m, got {self.max_gap!r}")


def _anchored_height(joints: np.ndarray, state: np.ndarray, phase: np.ndarray, graph: ElevationGraph):
    """Anchor code (B,), anchored part's mean position (B, 3) and its height above the perceived
    surface under it (B,) (NaN off the graph)."""
    code = anchor_code(state, phase)                                    # (B,)
    W = anchor_weights()[code]                                          # (B, 55) mean over anchored joints
    x = np.einsum("bj,bjc->bc", W, joints)                              # (B, 3) anchored part's mean position
    return code, x, x[:, 2] - graph.height_at(x[:, :2])


def floor_offset(joints: np.ndarray, state: np.ndarray, phase: np.ndarray, graph: ElevationGraph,
                 foot_height: np.ndarray, kappa: float, max_gap: float = GroundingConfig.max_gap) -> np.ndarray:
    """(B, 3) vertical offsets (x = y = 0) grounding the stance feet of ``joints (B, 55, 3)``.

    ``foot_height (B,)`` is the mean height of a body's ankle and foot joints above the floor
    when it stands (from its start pose).  A body whose feet are more than ``max_gap`` from that
    height over the perceived surface under them is left alone: that surface is not their floor."""
    code, _, above = _anchored_height(joints, state, phase, graph)
    gap = foot_height - above                                           # (B,) NaN off the graph
    feet = (code <= 2) & (np.abs(gap) <= max_gap)                       # NaN compares False
    out = np.zeros((len(code), 3))
    out[:, 2] = np.where(feet, kappa * gap, 0.0)
    return out


def anchor_on_floor(joints: np.ndarray, state: np.ndarray, phase: np.ndarray, graph: ElevationGraph,
                    foot_height: np.ndarray, margin: float) -> np.ndarray:
    """(B,) False where the anchored part is a foot more than ``margin`` above its standing height
    over the perceived floor (no-skating then leaves the body alone: its phase names a swinging foot)."""
    code, _, above = _anchored_height(joints, state, phase, graph)
    return (code > 2) | ~(above > foot_height + margin)


def upright_rotation(r6: np.ndarray, state: np.ndarray, kappa: float) -> np.ndarray:
    """(B, 3, 3) world rotations taking ``kappa`` of the root tilt out of standing and walking bodies.

    The root's up axis (third column of R(r6 (B, 6)): world z for an upright body, as the
    start bodies stand) is turned towards world z by ``kappa`` of the angle between them, about
    their common perpendicular; identity while sitting or lying (their tilt is the posture) or
    when already upright.  The same loop drift as the height's tilts the body forward a few
    tenths of a degree per tick otherwise.
    """
    R = np.asarray(rotations.rot6d_to_matrix(np.asarray(r6, np.float64)))      # (B, 3, 3)
    up = R[:, :, 2]                                                             # (B, 3) root up axis, world
    axis = np.cross(up, np.array([0.0, 0.0, 1.0]))                              # (B, 3) |axis| = sin θ
    s = np.linalg.norm(axis, axis=-1)
    theta = np.arctan2(s, up[:, 2])                                             # (B,) tilt angle
    upright_state = (np.asarray(state) == AnchorState.IDLE) | (np.asarray(state) == AnchorState.LOCOMOTION)
    angle = np.where(upright_state & (s > 1e-9), kappa * theta, 0.0)
    unit = axis / np.maximum(s, 1e-12)[:, None]
    return np.asarray(rotations.axis_angle_to_matrix(unit * angle[:, None]))   # (B, 3, 3)
