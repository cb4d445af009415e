"""Final goal t_G from GoalNet's t̂_g and the elevation filter F (DEMOS §3.3).

The paper samples "the final root position from N(t̂_g, σ_t² I) × F, σ_t = 2
... adjust the z-axis position according to the elevation map ... orientation
according to a possible path from t_0 to t̂_G".  Here, on an
:class:`~demos_ros.core.synthesis.elevation_graph.ElevationGraph`:

* **F** (:func:`goal_filter`): the cells whose surface suits the state hint
  and that the body can reach from its start (the start's walkable region,
  computed once per graph): IDLE / LOCOMOTION -> walkable FLOOR; SITTING ->
  SEAT cells (and BED cells no higher than a seat, a bed edge is sat on,
  with ``sit_on_beds``) a body steps onto from that region within
  ``reach``; LYING -> BED cells within ``bed_reach``.  Seat and bed cells
  count only where the surface covers most of the cell (min_coverage), not
  at the rim cells it just touches.  An empty F falls back
  to the walkable floor of the region, the goal's ``note`` says so.
* **Sampling**: one cell of F with probability ∝ N(cell centre | t̂_g,xy,
  σ_t² I) (σ_t = 2 m, paper), in xy (z comes from the map); log-weights
  shifted by their maximum, so a t̂_g far outside the window still gives a
  distribution.  Deterministic for a seeded ``rng``.
* **z**: the pelvis above the cell's surface height h: standing
  h + standing_pelvis · height_scale, sitting h + sitting_pelvis, lying
  h + lying_pelvis.  The figures were measured on the procedural generator
  (demos_ros.core.procedural MotionGenerator, programs "sit" and "lie" in
  procedural rooms 0-5, default body-shape spread, pelvis = MotionRecord.t,
  medians over the segments): standing (20 idle segments) 0.89-1.03 m above
  the floor, median 0.92; sitting (6 sit_idle) 0.13-0.16 m above the seat
  top, median 0.14; lying (4 lie_idle) 0.10-0.13 m above the mattress top,
  median 0.12.
* **Orientation**: the arrival yaw of the A* route from the start (paper: "a
  possible path from t_0").  SITTING: the body walks up to the seat, turns
  and sits, so it faces away from the seat: the yaw of the last step (floor
  -> seat) turned by π.  LYING: the body lies along the bed region's major
  axis (its principal axis from the elevation graph); the heading
  (:func:`~demos_ros.core.rotations.body_heading` of a lying body points
  from the head to the feet) points from the goal cell towards the far end
  of the bed along that axis (more room for the legs), the sitting yaw's
  side of the axis when the cell is at the middle.  ``r6`` is Rz(yaw) in
  6-D: for LYING that is the heading only, the posture is PoseNet's.

Approach (:func:`approach_goal`, beyond the paper).  A training sample's goal is the pelvis
at the first frame of the rest that ends its walk (``MotionRecord.goals``; the pelvis moves
under 1.2 cm in the second after it), with that body's own standing height and arrival
heading: procedural walks 0.6-0.9 m from their goal move at 0.79 m/s and stand on it 2 s
later.  The RouteNet trained on the motion before Step 9 did not: its 2 s route ended
0.6-0.7 m short of the goal from any distance (0.63 m from 2.1 m away, still walking), and
within about 0.9 m it barely moved (0.18 m in 2 s from 0.88 m, 0.06 m from 0.68 m), so
bodies stood idle 0.6-0.85 m short.  The goal's z and yaw do not explain it (±0.1 m of z or the approach yaw move the
route's end by under 3 cm).  So a floor goal nearer than ``approach_distance`` is shown to
the networks that far ahead on the line from the body through it; the goal check and the
reported goal keep the goal itself, and once it is reached the networks see the goal itself
again (a body stopping there).  Measured in procedural rooms (``room_source`` seeds 0-7,
15 s, those weights): approach_distance 0 reaches 2/8 goals, 3.0 reaches 8/8, closer
(1.0-2.0 m) leaves room 1 standing 0.47-0.70 m short at 12 s.  The point shown is not
checked against the map: near a wall or a bend it may lie beyond the wall, while the route
correction still turns the route along the A* path to the goal itself.

User goals (:func:`check_goal`) are validated instead of sampled: NaN/inf,
outside the window, unknown ground, inside an obstacle or closer than the
body radius to one, no seat/bed near a SITTING/LYING goal, unreachable ->
``ok=False`` and a reason a log can print; else the snapped goal (the point
itself on clear floor, else the nearest walkable / seat / bed cell centre
within goal_snap_radius) with its route.

Costs (1 thread, 2-core host shared with other work, medians; procedural
rooms 0, 1, 3 at 245-356 k points, 61 x 61 cells, start and t̂_g inside
the room): :func:`sample_goal` 0.6 ms for IDLE / LOCOMOTION (F is a
comparison, the rest the route), 1.0 ms for SITTING (F 0.3 ms), 2.0 ms for
LYING (F 1.2 ms: bed_reach has ~3x the offsets of reach); one
:func:`check_goal` 0.8-1.2 ms.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from demos_ros.core.constants import AnchorState
from demos_ros.core.rotations import matrix_from_yaw, matrix_to_rot6d
from demos_ros.core.synthesis.elevation_graph import (CellClass, ElevationGraph, Route, Unreachable,
                                                      approachable, nearest_cell, plan, start_cell)

__all__ = ["Goal", "GoalCheck", "GoalConfig", "GoalError", "approach_goal", "check_goal", "goal_filter",
           "sample_goal"]


class GoalError(ValueError):
    """An input of goal sampling is unusable (NaN prediction, invalid state hint)."""


@dataclass(frozen=True)
class GoalConfig:
    """Goal sampling around GoalNet's prediction and the goal pelvis heights."""

    sigma_t: float = 2.0             # σ_t, m, std of the N(t̂_g, σ_t² I) the goal is drawn from (paper 2)
    standing_pelvis: float = 0.92    # m, standing pelvis above the floor surface (procedural median, 0.89-1.03)
    height_scale: float = 1.0        # body height / the procedural bodies' (scales standing_pelvis only)
    sitting_pelvis: float = 0.14     # m, seated pelvis above the seat top (procedural median, 0.13-0.16)
    lying_pelvis: float = 0.12       # m, lying pelvis above the mattress top (procedural median, 0.10-0.13)
    sit_on_beds: bool = True         # SITTING goals may also be BED cells no higher than a seat (a bed edge)
    # m, beyond the paper: a floor goal closer than this is shown to the networks this far ahead on the
    # line from the body to it (approach_goal; 0: the goal itself).  Procedural rooms 0-7, 15 s: 3.0
    # reaches 8/8 goals, 0 reaches 2/8 (module docstring)
    approach_distance: float = 3.0

    def __post_init__(self) -> None:
        for name in ("sigma_t", "standing_pelvis", "height_scale", "sitting_pelvis", "lying_pelvis"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"GoalConfig.{name} must be a positive number, got {v}")
        if not (math.isfinite(self.approach_distance) and self.approach_distance >= 0):
            raise ValueError(f"GoalConfig.approach_distance must be >= 0 m (0: off), got {self.approach_distance}")


@dataclass(frozen=True)
class Goal:
    """A goal: pelvis position ``t`` (3,) world, heading ``yaw`` and its 6-D ``r6`` (6,) =
    Rz(yaw), anchor ``state`` at the goal, the ``route`` from the start and a ``note`` (empty,
    or why the goal is not what was asked, e.g. the floor fallback)."""

    t: np.ndarray
    yaw: float
    r6: np.ndarray
    state: AnchorState
    route: Route
    note: str = ""


@dataclass(frozen=True)
class GoalCheck:
    """Verdict on a user goal: ``ok``, the ``reason`` when not, the snapped ``goal`` when ok."""

    ok: bool
    reason: str = ""
    goal: Optional[Goal] = None


_FLOOR_STATES = (AnchorState.IDLE, AnchorState.LOCOMOTION)


def _state(hint) -> AnchorState:
    try:
        s = AnchorState(int(hint))
    except (TypeError, ValueError):
        s = AnchorState.INVALID
    if s == AnchorState.INVALID:
        raise GoalError(f"state hint must be IDLE, LOCOMOTION, SITTING or LYING, got {hint!r}")
    return s


def _targets(graph: ElevationGraph, state: AnchorState, cfg: GoalConfig) -> np.ndarray:
    """(H, W) surface cells a SITTING / LYING body ends on: SEAT / BED cells the surface covers
    for the most part (min_coverage; not the rim cells it only touches)."""
    covered = graph.coverage >= graph.cfg.min_coverage
    if state == AnchorState.LYING:
        return covered & (graph.cls == CellClass.BED)
    seat = graph.cls == CellClass.SEAT
    if cfg.sit_on_beds:
        seat = seat | ((graph.cls == CellClass.BED) & (graph.height - graph.z_floor <= graph.cfg.seat_height[1]))
    return covered & seat


def _reach(graph: ElevationGraph, state: AnchorState) -> float:
    return graph.cfg.bed_reach if state == AnchorState.LYING else graph.cfg.reach


def goal_filter(graph: ElevationGraph, component: int, state, cfg: GoalConfig = GoalConfig()) -> np.ndarray:
    """(H, W) bool: F, the cells a body in walkable region ``component`` may end on in ``state``."""
    state = _state(state)
    if state in _FLOOR_STATES:
        return graph.component == component
    return approachable(graph, _targets(graph, state, cfg), component, _reach(graph, state))


def _wrap(a: float) -> float:
    return float(math.atan2(math.sin(a), math.cos(a)))


def _make_goal(graph: ElevationGraph, route: Route, end_xy: np.ndarray, state: AnchorState,
               cfg: GoalConfig, note: str = "") -> Goal:
    """Goal at ``end_xy`` (2,) reached by ``route``: z and yaw for ``state`` (module docstring)."""
    ij = graph.cell_of(end_xy)[0]
    h = float(graph.height[ij[0], ij[1]])
    if state in _FLOOR_STATES:
        z, yaw = h + cfg.standing_pelvis * cfg.height_scale, route.yaw
    elif state == AnchorState.SITTING:
        z, yaw = h + cfg.sitting_pelvis, _wrap(route.yaw + math.pi)
    else:
        z = h + cfg.lying_pelvis
        k = int(graph.region[ij[0], ij[1]])
        axis = graph.region_axis[k]                                            # (2,) unit major axis
        s = float(np.dot(end_xy - graph.region_centroid[k], axis))            # position along the bed
        if abs(s) >= 0.5 * graph.cfg.cell:
            sign = -1.0 if s > 0 else 1.0                                      # towards the far end
        else:
            sit = route.yaw + math.pi
            sign = 1.0 if axis[0] * math.cos(sit) + axis[1] * math.sin(sit) >= 0 else -1.0
        yaw = float(math.atan2(sign * axis[1], sign * axis[0]))
    t = np.array([end_xy[0], end_xy[1], z])
    r6 = np.asarray(matrix_to_rot6d(matrix_from_yaw(np.float64(yaw))), dtype=np.float64)
    return Goal(t, float(yaw), r6, state, route, note)


def _xy(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).ravel()
    if a.size not in (2, 3):
        raise GoalError(f"{what} must be (x, y) or (x, y, z), got shape {np.shape(v)}")
    if not np.isfinite(a).all():
        raise GoalError(f"{what} {a.tolist()} contains NaN or inf")
    return a[:2]


def sample_goal(graph: ElevationGraph, start_t, t_hat_g, state_hint, rng: np.random.Generator,
                cfg: GoalConfig = GoalConfig()) -> Goal:
    """Draw t_G from N(t̂_g, σ_t² I) × F (module docstring) for a body at pelvis ``start_t`` (3,)
    with GoalNet's ``t_hat_g`` (3,) and ``state_hint`` (AnchorState).  Raises :class:`GoalError`
    for NaN inputs or an invalid hint and :class:`Unreachable` when the start has no walkable
    cell within snap_radius.  0.6-2 ms (61 x 61 cells, module docstring)."""
    state = _state(state_hint)
    s_xy = _xy(start_t, "start_t")
    g_xy = _xy(t_hat_g, "t_hat_g")
    _, s_ij = start_cell(graph, s_xy)
    comp = int(graph.component[s_ij[0], s_ij[1]])
    F = goal_filter(graph, comp, state, cfg)
    note = ""
    if not F.any():
        what = "seat" if state == AnchorState.SITTING else "bed"
        note = (f"no {what} reachable from the start for a {state.name} goal; "
                "fell back to the walkable floor of the start's region")
        state, F = AnchorState.IDLE, graph.component == comp
    cells = np.argwhere(F)                                                     # (K, 2)
    xy = graph.centre(cells)                                                   # (K, 2)
    logw = -np.sum((xy - g_xy) ** 2, axis=1) / (2.0 * cfg.sigma_t ** 2)        # (K,)
    w = np.exp(logw - logw.max())
    k = int(rng.choice(len(cells), p=w / w.sum()))
    end = xy[k]
    route = plan(graph, s_xy, end, reach=None if state in _FLOOR_STATES else _reach(graph, state))
    return _make_goal(graph, route, end, state, cfg, note)


def check_goal(graph: ElevationGraph, start_t, goal, state_hint=None, cfg: GoalConfig = GoalConfig()) -> GoalCheck:
    """Validate a user goal (x, y) or (x, y, z; z is recomputed from the map) for a body at
    ``start_t``; ``state_hint`` None takes the state from the goal cell (FLOOR -> IDLE, SEAT ->
    SITTING, BED -> LYING).  Never raises for a bad goal: ``ok=False`` with the reason."""
    try:
        g = _xy(goal, "the goal")
        s = _xy(start_t, "the start")
        state = None if state_hint is None else _state(state_hint)
    except GoalError as exc:
        return GoalCheck(False, str(exc))
    ij = graph.cell_of(g)[0]
    if not graph.inside(ij[None])[0]:
        lo, hi = graph.bounds
        return GoalCheck(False, f"the goal ({g[0]:.2f}, {g[1]:.2f}) lies outside the elevation graph window "
                                f"x {lo[0]:.2f}..{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}")
    klass = CellClass(int(graph.cls[ij[0], ij[1]]))
    if state is None:
        state = {CellClass.SEAT: AnchorState.SITTING, CellClass.BED: AnchorState.LYING}.get(klass, AnchorState.IDLE)
    end = g
    if state in _FLOOR_STATES and klass in (CellClass.SEAT, CellClass.BED):
        return GoalCheck(False, f"the goal ({g[0]:.2f}, {g[1]:.2f}) is on a {klass.name} surface but the state "
                                f"hint {state.name} asks for floor")
    if state not in _FLOOR_STATES:
        targets = _targets(graph, state, cfg)
        cell = ij if targets[ij[0], ij[1]] else nearest_cell(graph, targets, g, graph.cfg.goal_snap_radius)
        if cell is None:
            what = "seat" if state == AnchorState.SITTING else "bed"
            return GoalCheck(False, f"no {what} surface within goal_snap_radius={graph.cfg.goal_snap_radius} m "
                                    f"of the {state.name} goal ({g[0]:.2f}, {g[1]:.2f}) (its cell is {klass.name})")
        end = graph.centre(cell)[0]
    try:
        route = plan(graph, s, end, reach=None if state in _FLOOR_STATES else _reach(graph, state))
    except Unreachable as exc:
        return GoalCheck(False, str(exc))
    end = route.points[-1]
    return GoalCheck(True, "", _make_goal(graph, route, end, state, cfg))


def approach_goal(body_t: np.ndarray, goal_t: np.ndarray, floor: np.ndarray, distance: float) -> np.ndarray:
    """(B, 3) goals as the networks are to see them: the goal ``goal_t`` (B, 3) of each body at
    pelvis ``body_t`` (B, 3), except that a ``floor`` (B,) bool goal (standing: IDLE /
    LOCOMOTION) closer than ``distance`` m horizontally moves to ``distance`` m from the body on
    the line through it (z kept).  The training goal of a walk is the pelvis where the walk ends
    and the networks slow down well before it (GoalConfig.approach_distance); the goal check
    still uses the goal itself, so the body stops once within the tolerance.  ``distance`` 0 or
    a body on its goal leaves the goal as it is."""
    body_t, goal_t = np.asarray(body_t, np.float64), np.asarray(goal_t, np.float64)
    d = goal_t[:, :2] - body_t[:, :2]                                          # (B, 2)
    dist = np.linalg.norm(d, axis=1)                                           # (B,) horizontal
    move = np.asarray(floor, bool) & (dist < distance) & (dist > 1e-6)         # (B,)
    ahead = body_t[:, :2] + d * (distance / np.where(move, dist, 1.0))[:, None]   # (B, 2)
    out = goal_t.copy()
    out[:, :2] = np.where(move[:, None], ahead, goal_t[:, :2])
    return out
