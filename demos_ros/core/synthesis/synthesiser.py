"""The online DEMOS loop (paper §3.4) for B bodies: perceive, hypothesise, blend, correct, execute.

    synth = Synthesiser(nets, body_model, SynthesisConfig.from_config(), method="demos", seed=0)
    synth.reset(starts, cloud)                 # starts: (B, 3) x, y, yaw on the floor (or BodyState)
    synth.set_goal([(4.0, 2.0, 0.0)])          # a user goal per body, checked; None: GoalNet samples one
    for _ in range(600):                       # 20 s at 30 FPS
        if new_cloud: synth.update_scene(cloud, stamp)   # prepared over loop.scene_ticks ticks of step()
        out = synth.step()                     # the execution frame of every body (SynthesisFrame)

A live node prepares each new cloud in a worker thread (:meth:`Synthesiser.prepare_scene`
touches no state of the synthesiser) and swaps it in on its timer thread before a tick
(:meth:`Synthesiser.use_scene`), so a large cloud does not delay the tick.  On one thread,
:meth:`Synthesiser.update_scene` spreads the same preparation over ``loop.scene_ticks`` ticks
(:func:`prepare_scene_stages`, a fixed share of its stages at the start of each :meth:`step`)
and swaps the complete scene in; the previous one is used until then, and a newer cloud
supersedes one still in preparation.

One tick T with ``method = "demos"``:

1. the current bodies are the execution frames of S̈_{T−1} (the reset bodies at T = 0);
2. :func:`~demos_ros.core.synthesis.tick_inputs.tick_inputs` gives the networks the
   perceived scene around each body (SAP, BEP, nearest points) and the goal -- a floor goal
   nearer than ``goal.approach_distance`` shown that far ahead on the line to it
   (:func:`~demos_ros.core.synthesis.goals.approach_goal`; the networks trained on the motion
   before Step 9 stopped 0.6-0.7 m short of it otherwise); with ``loop.prefetch_inputs`` they
   were made at the end of the tick before, and are used when scene, bodies and goals are still
   the same (else made again: the motion is the same either way);
3. RouteNet and PoseNet hypothesise Ŝ_T (K = 60 future frames, z^p ~ N(0, I) from the
   synthesiser's seeded generator), mapped back to the world; beyond the paper, RouteNet's
   route is slowed to ``loop.max_speed`` and, with ``loop.route_to_goal``, kept from running
   past a floor goal before PoseNet reads it (:mod:`~demos_ros.core.synthesis.route_length`);
4. blending (Eq. blending, ν = 4): S̈_T = blend(S̈_{T−1}, Ŝ_T), S̈_0 = Ŝ_0;
5. route correction towards the A* route on the elevation graph of the perceived cloud
   (velocity spectra, low-pass, M_rot at m = 15), re-planned every ``loop.replan_every`` ticks,
   on a new graph and on a new goal; while a moving obstacle cuts the way (the goal's walkable
   region is not the body's on the current graph) the route leads to the body's region's cell
   nearest the goal (:func:`~demos_ros.core.synthesis.elevation_graph.plan_towards`) and the
   goal stays: the next graph without the obstacle routes to it again;
6. beyond the paper, a joint of the execution frame that would step farther than
   ``loop.max_joint_step`` from the previous output moves the pose (not the root) back towards
   the previous frame's (:func:`~demos_ros.core.synthesis.joint_speed.limit_joint_step`); then
   no-skating: the anchored part of the execution frame (state and phase) is moved
   κ = 0.6 of the way back to where it was in the previous execution frame; then, beyond the
   paper, stance feet are grounded on the perceived floor (:mod:`.grounding`); both root
   offsets are scaled down where they would carry a joint past ``loop.max_joint_step``
   (:func:`~demos_ros.core.synthesis.joint_speed.limit_offset_step`); then, beyond the paper
   and on the output frame only, planted feet are locked where they were put down, the legs
   re-posed by two-bone IK (:mod:`.foot_lock`; the latent buffer, and what no-skating holds
   next tick, stay the networks');
7. the execution frame S̈_T[0] is output; a body within ``loop.goal_tolerance`` of its goal
   (horizontal distance) reports ``goal reached`` once and then stops there (``on_goal:
   stop``: its goal stays, the networks keep it idle) or gets a new GoalNet goal (``next``).
   A body whose GoalNet sampling found no reachable goal (e.g. it stands outside the scanned
   window) tries again ``loop.replan_every`` ticks later, not at every tick (GoalNet and the
   perception of the whole batch run for each try).
   The check compares the output pelvis with the accepted goal (the user's point, or the
   walkable cell centre it was snapped to) in x, y of the world frame, every tick.

With ``loop.hypothesis_every = n > 1`` (beyond the paper, which hypothesises every tick) steps
2-4 run every n-th tick (and at once on a new or reached goal); the ticks in between execute the next
frame of S̈ (``S̈_T = S̈_{T−1}`` shifted by one), and steps 5-7 still run every tick.

The paper's baselines run in the same API (``method``): ``concat`` -- one hypothesis executed
frame by frame for K frames, then the next one from the last executed frame (no blending, no
correction: the Responsiveness comparison) -- and ``iterative`` -- a hypothesis every tick of
which only the first frame is executed (no buffer: the Stability comparison).

Everything is deterministic for a seed: the generator draws z^g and z^p in a fixed order and
the goal sampling uses a numpy Generator seeded from the same seed.
"""
from __future__ import annotations

import dataclasses
import enum
import logging
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
import torch

from demos_ros.core import grid_kernels, point_kernels, rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.constants import NUM_BETAS, NUM_STATES, AnchorState
from demos_ros.core.nets.bundle import Networks
from demos_ros.core.nets.inputs import to_world
from demos_ros.core.synthesis.blending import blend
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.elevation_graph import BUILD_STAGES, ElevationGraph, Unreachable, plan, plan_towards
from demos_ros.core.synthesis.goals import Goal, approach_goal, check_goal, sample_goal
from demos_ros.core.synthesis.latent import LatentMotion
from demos_ros.core.synthesis.grounding import anchor_on_floor, floor_offset, upright_rotation
from demos_ros.core.synthesis.foot_lock import BALL, FootLock
from demos_ros.core.synthesis.joint_speed import limit_joint_step, limit_offset_step
from demos_ros.core.synthesis.no_skating import anchor_weights, apply_offset, no_skating_offset
from demos_ros.core.synthesis.route_correction import correct_route
from demos_ros.core.synthesis.route_length import route_length_limits
from demos_ros.core.synthesis.stages import StageRunner, drain
from demos_ros.core.synthesis.start_pose import standing_start
from demos_ros.core.synthesis.tick_inputs import SCENE_STAGES, BodyState, TickScene, tick_inputs
from demos_ros.core.synthesis.traced_networks import TracedTick

__all__ = ["GoalStatus", "METHODS", "PREPARE_STAGES", "PreparedScene", "SynthesisError", "SynthesisFrame",
           "Synthesiser", "prepare_scene", "prepare_scene_stages"]

log = logging.getLogger(__name__)

METHODS = ("demos", "concat", "iterative")


class SynthesisError(RuntimeError):
    """The synthesiser cannot run as asked (no scene yet, wrong batch size...); the message says what to do."""


class GoalStatus(enum.IntEnum):
    """Where a body stands with its goal (the ROS node's diagnostics print these names)."""

    NONE = 0        # no goal (and none could be sampled)
    ACTIVE = 1      # walking towards it
    REACHED = 2     # within goal_tolerance; stopped there (on_goal = stop)
    REFUSED = 3     # the last user goal was unreachable or invalid; the body holds its previous goal


@dataclass
class SynthesisFrame:
    """The execution frame of B bodies at one tick, world frame."""

    tick: int
    stamp: float                    # s, scene time of the tick (tick / FPS after the last reset)
    t: np.ndarray                   # (B, 3) pelvis, m
    r6: np.ndarray                  # (B, 6) root orientation
    latent: np.ndarray              # (B, 32) θp
    hand: np.ndarray                # (B, 24) θh
    body_pose: np.ndarray           # (B, 21, 3) axis-angle, decoded θp (legs re-posed by the foot lock)
    betas: np.ndarray               # (B, 10)
    joints: np.ndarray              # (B, 55, 3) SMPL-X joints, m
    state: np.ndarray               # (B,) AnchorState of the execution frame
    phase: np.ndarray               # (B,) p̂ in [0, 1)
    goal_t: np.ndarray              # (B, 3) current goal pelvis position (NaN: none)
    goal_status: list[GoalStatus]   # per body
    plan_t: np.ndarray = None       # (B, K, 3) the planned route: pelvis positions of the latent buffer S̈_T
    events: list[str] = field(default_factory=list)          # "body 0: goal reached", refusals...
    timings: dict[str, float] = field(default_factory=dict)  # s spent in scene (preparing a cloud), perception,
    # networks, blending, astar


@dataclass(frozen=True)
class PreparedScene:
    """A cloud made ready for the loop (:meth:`Synthesiser.prepare_scene`): indexed and graphed."""

    scene: TickScene                # the cloud at the perception and the crop voxels
    graph: ElevationGraph           # its elevation graph around the body it was built for
    points: int                     # finite points of the cloud


def _yaw_r6(yaw: np.ndarray) -> np.ndarray:
    """(B, 6) 6-D of Rz(yaw)."""
    return np.asarray(rotations.matrix_to_rot6d(rotations.matrix_from_yaw(np.asarray(yaw, np.float64))))


#: stages of :func:`prepare_scene_stages` after its checks: those of the TickScene (SCENE_STAGES + 1)
#: and of the elevation graph (BUILD_STAGES + 1); 9 = three equal slices of 3
PREPARE_STAGES = SCENE_STAGES + BUILD_STAGES + 2


def prepare_scene(cloud: np.ndarray, centre: np.ndarray, cfg: SynthesisConfig) -> PreparedScene:
    """A cloud (N, 3) indexed for perception (TickScene) and its elevation graph around ``centre`` (3,)."""
    return drain(prepare_scene_stages(cloud, centre, cfg))


def prepare_scene_stages(cloud: np.ndarray, centre: np.ndarray, cfg: SynthesisConfig):
    """:func:`prepare_scene` as a generator: it yields (None) once after checking the cloud and the
    centre (a bad one raises :class:`SynthesisError` there), then runs the work in
    :data:`PREPARE_STAGES` stages (a yield between two) and returns the PreparedScene.
    :func:`prepare_scene` runs this code at once; :meth:`Synthesiser.update_scene` a slice of it
    per tick (``loop.scene_ticks``)."""
    pts = np.asarray(cloud, np.float32)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise SynthesisError(f"update_scene: the cloud must be a non-empty (N, 3) array, got shape {pts.shape}")
    x, y, z, finite = point_kernels.split_xyz(pts)           # one pass: three columns, and the finiteness
    if not finite:
        keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
        x, y, z = x[keep], y[keep], z[keep]
    if len(x) == 0:
        raise SynthesisError("update_scene: the cloud has no finite point; send a cloud with x, y, z set")
    centre = np.asarray(centre, np.float64).reshape(3)
    if not np.isfinite(centre).all():
        raise SynthesisError(f"prepare_scene: the graph centre must be finite, got {centre.tolist()}")
    yield                                                        # the checks
    scene = yield from TickScene.from_points_stages((x, y, z), cfg.perception, crop_voxel=cfg.loop.crop_voxel)
    yield                                                        # 1-3: crop voxel pass, perception cloud, crop index
    step = max(1, len(x) // 20000)                               # ≤ 20 k points for the percentiles (ms, not 10s of ms)
    sx, sy = x[::step], y[::step]
    z_floor = float(floor_under((sx, sy, z[::step]), centre[None, :2])[0])
    half = cfg.graph.half_size                                   # the scanned extent, at most half_size around body 0
    (x_lo, x_hi), (y_lo, y_hi) = np.percentile(sx, (0.1, 99.9)), np.percentile(sy, (0.1, 99.9))
    lo = np.maximum(np.array([x_lo, y_lo]) - 0.5, centre[:2] - half)
    hi = np.minimum(np.array([x_hi, y_hi]) + 0.5, centre[:2] + half)
    bounds = (lo, np.maximum(hi, lo + cfg.graph.cell))
    # 4-9: floor and checks, cells, tops, classes, blocked boxes, the rest (1-3, 4-6, 7-9: about equal)
    graph = yield from ElevationGraph.build_stages((x, y, z), centre, z_floor, cfg.graph, bounds=bounds)
    return PreparedScene(scene, graph, len(x))


def _key(cur: BodyState, goal_t: np.ndarray, goal_r: np.ndarray) -> tuple[np.ndarray, ...]:
    """What the networks' inputs are made from, besides the scene."""
    return cur.t, cur.r6, cur.betas, cur.latent, cur.hand, cur.phase, goal_t, goal_r


def floor_under(cloud, xy: np.ndarray) -> np.ndarray:
    """(B,) floor height under each xy: the 2nd percentile of the cloud's z within 1 m (B is small).
    ``cloud`` (N, 3), or its (x, y, z) columns (faster: contiguous)."""
    x, y, z = cloud if isinstance(cloud, tuple) else (cloud[:, 0], cloud[:, 1], cloud[:, 2])
    out = np.empty(len(xy))
    for b, p in enumerate(np.asarray(xy, np.float64)):
        near = z[(x - p[0]) ** 2 + (y - p[1]) ** 2 < 1.0]                   # float64 squares, as a row sum of two
        out[b] = np.percentile(near if len(near) else z, 2)
    return out


class Synthesiser:
    """The DEMOS loop and its two baselines over B bodies; see the module docstring."""

    def __init__(self, nets: Networks, body_model: BodyModel, cfg: SynthesisConfig = SynthesisConfig(),
                 method: str = "demos", seed: int = 0) -> None:
        if method not in METHODS:
            raise SynthesisError(f"unknown method {method!r}; one of {list(METHODS)}")
        self.nets, self.cfg, self.method, self.seed = nets, cfg, method, int(seed)
        self.body_model = body_model
        self.joints_of = BodyJoints.build(body_model, nets.prior)
        self._tick_nets = TracedTick(nets.route, nets.pose)                  # eager or traced (loop.net_fast_path)
        if cfg.loop.flush_denormal:
            torch.set_flush_denormal(True)
        point_kernels.warm_up()                          # the cloud and grid kernels compiled (or loaded) before
        grid_kernels.warm_up()                           # the first cloud
        self._scene: Optional[TickScene] = None
        self._graph: Optional[ElevationGraph] = None
        self._latent: Optional[LatentMotion] = None
        self._hypothesis: Optional[LatentMotion] = None
        self._bodies: Optional[BodyState] = None
        self._preparing: Optional[StageRunner] = None      # the newest cloud, prepared a slice per tick
        self._prefetched = None                            # (scene, key, tick_inputs) of the next hypothesis

    # ------------------------------------------------------------------ inspection
    @property
    def latent(self) -> Optional[LatentMotion]:
        """S̈_T, the latent motion buffer after the last tick (None before the first)."""
        return self._latent

    @property
    def hypothesis(self) -> Optional[LatentMotion]:
        """Ŝ_T, the networks' hypothesis of the last tick (world frame)."""
        return self._hypothesis

    @property
    def graph(self) -> Optional[ElevationGraph]:
        """The elevation graph of the scene in use (around body 0; a cloud in preparation is not in use yet)."""
        return self._graph

    @property
    def preparing(self) -> bool:
        """Whether a cloud from :meth:`update_scene` is in preparation (the previous scene is used until it is done)."""
        return self._preparing is not None

    @property
    def batch(self) -> int:
        return 0 if self._bodies is None else len(self._bodies)

    # ------------------------------------------------------------------ set-up
    def reset(self, starts, cloud: np.ndarray, betas: Optional[np.ndarray] = None, stamp: float = 0.0) -> None:
        """Start B bodies in ``cloud`` (N, 3).

        ``starts`` is a :class:`BodyState` or (B, 3) ``(x, y, yaw)`` of bodies standing on the
        floor under them (the rest pose; z from the elevation graph's floor and the body's
        standing pelvis height).  ``betas`` (B, 10) shapes (default 0).
        """
        self._generator = torch.Generator().manual_seed(self.seed)
        self._rng = np.random.default_rng(self.seed)
        self._tick, self._t0 = 0, float(stamp)
        self._latent = self._hypothesis = self._prefetched = None
        self._joints_prev = None
        self._plan_age = 0
        self._exec_index, self._new_goal = 0, False
        if isinstance(starts, BodyState):
            bodies = starts
        else:
            s = np.asarray(starts, np.float64)
            if s.ndim != 2 or s.shape[1] != 3 or not np.isfinite(s).all():
                raise SynthesisError(f"reset: starts must be finite (B, 3) x, y, yaw, got shape {s.shape}")
            B = len(s)
            b = np.zeros((B, NUM_BETAS)) if betas is None else np.asarray(betas, np.float64).reshape(B, NUM_BETAS)
            stands = [standing_start(self.body_model, b[i]) for i in range(B)]        # quiet standing per shape
            with torch.no_grad():
                latent = self.nets.prior.encode(torch.as_tensor(np.stack([p for p, _ in stands]),
                                                                dtype=torch.float32)).mean.double().numpy()
            z = floor_under(np.asarray(cloud, np.float32), s[:, :2]) + np.array([h for _, h in stands])
            bodies = BodyState(t=np.concatenate([s[:, :2], z[:, None]], 1), r6=_yaw_r6(s[:, 2]), betas=b,
                               latent=latent, hand=np.zeros((B, 24)), phase=np.zeros(B))
        self._bodies = bodies
        B = len(bodies)
        j = self.joints_of.joints(bodies.t, bodies.r6, bodies.betas, np.concatenate([bodies.latent, bodies.hand], 1))
        feet = anchor_weights()[0]                                                    # (55,) both feet
        floor = floor_under(np.asarray(cloud, np.float32), bodies.t[:, :2])           # (B,)
        self._foot_height = j[:, :, 2] @ feet - floor
        self._ball_height = j[:, BALL, 2].mean(1) - floor
        self._foot_lock = FootLock(self.cfg.foot_lock, B)
        self._state0 = np.full(B, int(AnchorState.IDLE))
        self._goal_t = np.full((B, 3), np.nan)
        self._goal_r = np.tile(_yaw_r6(np.zeros(1))[0], (B, 1))
        self._goal_floor = np.zeros(B, bool)                              # goal state IDLE / LOCOMOTION
        self._goal_status = [GoalStatus.NONE] * B
        self._sample_wait = np.zeros(B, np.int64)                        # ticks until a failed sampling is retried
        self._routes: list[Optional[np.ndarray]] = [None] * B
        self._pending: list[Optional[tuple]] = [None] * B                 # refused user goals, retried on re-plans
        self._events: list[str] = []
        self._drop_preparation()
        self.use_scene(self.prepare_scene(cloud), stamp)                  # at once: the first tick needs it

    def prepare_scene(self, cloud: np.ndarray, centre: Optional[np.ndarray] = None) -> PreparedScene:
        """Index a new cloud (N, 3) for perception and build its elevation graph around ``centre``
        (3,) (default: body 0 now).  Pure: it changes nothing in the synthesiser, so it may run in
        another thread while :meth:`step` runs (or, as :func:`prepare_scene`, in another process);
        hand the result to :meth:`use_scene`."""
        if centre is None:
            if self._bodies is None:
                raise SynthesisError("update_scene before reset: call reset(starts, cloud) first")
            centre = self._current().t[0]
        return prepare_scene(cloud, centre, self.cfg)

    def use_scene(self, prepared: PreparedScene, stamp: Optional[float] = None) -> None:
        """Swap in a scene from :meth:`prepare_scene` (cheap); the routes are re-planned at the next
        tick.  It is the newest scene: a cloud :meth:`update_scene` is still preparing is dropped."""
        if self._bodies is None:
            raise SynthesisError("use_scene before reset: call reset(starts, cloud) first")
        self._drop_preparation()
        self._install(prepared)

    def _install(self, prepared: PreparedScene) -> None:
        self._scene, self._graph = prepared.scene, prepared.graph
        self._plan_age = self.cfg.loop.replan_every             # re-plan at the next tick

    def _drop_preparation(self) -> None:
        if self._preparing is not None:
            self._preparing.close()
            self._preparing = None

    def update_scene(self, cloud: np.ndarray, stamp: Optional[float] = None) -> None:
        """A new cloud (N, 3) of the scene (static or with moving people): indexed for perception and
        its elevation graph rebuilt around body 0 (where it is now); the routes are re-planned once
        it is in use.

        With ``loop.scene_ticks = n > 1`` the work is spread over the next n ticks on this thread
        (:func:`prepare_scene_stages`, a fixed share of its stages per :meth:`step`, before the
        tick's perception): the previous scene stays in use until the new one is complete, and
        the n-th tick after this call uses the new one.  A newer cloud before that supersedes it
        (latest wins) and keeps its deadline: it is prepared over the ticks the superseded one had
        left, so with clouds more often than every n ticks a scene (the newest) is still swapped in
        every n ticks, at the cost of larger slices.  The cloud is checked here (a bad one raises
        :class:`SynthesisError` now); the result equals :func:`prepare_scene`'s.  With n = 1 it is
        :meth:`prepare_scene` then :meth:`use_scene`, at once.  With ``loop.scene_around_hypotheses``
        a tick expected to hypothesise runs no slice and the tick before it half a share
        (:meth:`_slice_shares`): the others take the rest, and the cloud is in use by the n-th
        tick (earlier when the last ones hypothesise)."""
        if self._bodies is None:
            raise SynthesisError("update_scene before reset: call reset(starts, cloud) first")
        n = self.cfg.loop.scene_ticks
        if n <= 1:
            self.use_scene(self.prepare_scene(cloud), stamp)
            return
        stages = prepare_scene_stages(cloud, self._current().t[0], self.cfg)
        next(stages)                                            # the checks: a bad cloud raises here
        if self._preparing is not None:                         # latest wins, by the superseded one's deadline
            n = max(1, self._preparing.ticks - self._preparing.age)
        self._drop_preparation()
        self._preparing = StageRunner(stages, PREPARE_STAGES, n, self._slice_shares(n))

    def _slice_shares(self, n: int) -> tuple:
        """How much of a staged cloud each of the next ``n`` ticks takes (``StageRunner.shares``):
        with ``loop.scene_around_hypotheses`` none on a tick expected to hypothesise, half on the
        tick before one when it prefetches the hypothesis' inputs, else 1."""
        if not self.cfg.loop.scene_around_hypotheses:
            return ()
        hyp = self._hypothesis_ticks(n + 1)
        before = self.cfg.loop.prefetch_inputs
        return tuple(0.0 if k in hyp else 0.5 if before and k + 1 in hyp else 1.0 for k in range(1, n + 1))

    def _hypothesis_ticks(self, n: int) -> frozenset:
        """Which of the next ``n`` ticks (1-based) will hypothesise, from the buffer's cadence as
        it is now (:meth:`_hold_next`; a goal or a divergence before then can add one)."""
        every = self._hypothesis_every()
        started, e, out = self._latent is not None, self._exec_index, set()
        for k in range(1, n + 1):
            if not started or e >= every - 1 or (k == 1 and self.method == "demos" and self._new_goal):
                out.add(k)
                started, e = True, 0
            else:
                e += 1
        return frozenset(out)

    def _advance_preparation(self, timings: dict) -> None:
        """This tick's slice of the cloud in preparation; swapped in when complete."""
        if self._preparing is None:
            return
        t = time.perf_counter()
        try:
            done, prepared = self._preparing.advance()
        except (SynthesisError, ValueError) as exc:            # e.g. a coordinate out of range, a window too large
            self._preparing = None
            self._events.append(f"the new cloud was dropped, the previous scene stays: {exc}")
            log.warning("the new cloud was dropped: %s", exc)
        else:
            if done:
                self._preparing = None
                self._install(prepared)
        timings["scene"] += time.perf_counter() - t

    def set_goal(self, goals, state_hint: Optional[Sequence] = None,
                 bodies: Optional[Sequence[int]] = None) -> list[str]:
        """User goals, one per body: ``(x, y)``, ``(x, y, yaw)`` or None (GoalNet samples one at the
        next tick).  Each goal passes the reachability check; a refused goal is reported (the body
        keeps its previous goal) and its reason returned, empty strings for accepted ones.
        ``bodies`` names the bodies the goals are for (default: all, in order); the others keep theirs."""
        B = self.batch
        if self._graph is None:
            raise SynthesisError("set_goal before reset: call reset(starts, cloud) first")
        which = list(range(B)) if bodies is None else [int(b) for b in bodies]
        if any(not 0 <= b < B for b in which):
            raise SynthesisError(f"set_goal: bodies {which} outside 0..{B - 1}")
        goals = list(goals) if isinstance(goals, (list, tuple)) else [goals] * len(which)
        if len(goals) != len(which):
            raise SynthesisError(f"set_goal: {len(goals)} goals for {len(which)} bodies")
        hints = [None] * len(which) if state_hint is None else list(state_hint)
        cur = self._current()
        reasons = []
        for b, g, hint in zip(which, goals, hints):
            self._pending[b] = None
            if g is None:
                self._goal_t[b] = np.nan
                self._goal_status[b] = GoalStatus.NONE
                self._sample_wait[b] = 0
                reasons.append("")
                continue
            g = np.asarray(g, np.float64).ravel()
            check = check_goal(self._graph, cur.t[b], g[:2] if len(g) >= 2 else g, hint, self.cfg.goal)
            if not check.ok or check.goal is None:
                msg = f"body {b}: goal refused: {check.reason}"
                self._events.append(msg)
                log.warning("%s", msg)
                self._goal_status[b] = GoalStatus.REFUSED
                if self.cfg.loop.retry_refused:
                    self._pending[b] = (g, hint)
                reasons.append(check.reason)
                continue
            yaw = float(g[2]) if len(g) >= 3 and np.isfinite(g[2]) else check.goal.yaw
            self._accept(b, check.goal, yaw)
            reasons.append("")
        return reasons

    def _retry_refused(self, cur: BodyState) -> None:
        """Check the refused user goals again on the current graph (a person or a car may have cut the
        way when they were set); an accepted one becomes the body's goal and the event says so."""
        for b, pending in enumerate(self._pending):
            if pending is None:
                continue
            g, hint = pending
            check = check_goal(self._graph, cur.t[b], g[:2], hint, self.cfg.goal)
            if check.ok and check.goal is not None:
                self._pending[b] = None
                yaw = float(g[2]) if len(g) >= 3 and np.isfinite(g[2]) else check.goal.yaw
                self._accept(b, check.goal, yaw)
                self._events.append(f"body {b}: the refused goal ({g[0]:.2f}, {g[1]:.2f}) is reachable now; accepted")

    def _accept(self, b: int, goal: Goal, yaw: float) -> None:
        self._goal_t[b] = goal.t
        self._goal_r[b] = _yaw_r6(np.array([yaw]))[0]
        self._goal_floor[b] = goal.state in (AnchorState.IDLE, AnchorState.LOCOMOTION)
        self._routes[b] = np.asarray(goal.route.points, np.float64)
        self._goal_status[b] = GoalStatus.ACTIVE
        self._new_goal = True                                                           # hypothesise at once
        if goal.note:
            self._events.append(f"body {b}: {goal.note}")

    # ------------------------------------------------------------------ one tick
    def _current(self) -> BodyState:
        """The current bodies: the execution frames of S̈_{T−1} (the reset bodies before the first tick)."""
        if self._latent is None:
            return self._bodies
        e = self._latent.execution_frame()
        return BodyState(t=e.t, r6=e.r6, betas=self._bodies.betas, latent=e.pose[:, :32], hand=e.pose[:, 32:],
                         phase=e.phase)

    def _sample_goals(self, cur: BodyState, need: np.ndarray) -> None:
        """GoalNet goals for the bodies in ``need`` (B,) bool, filtered by the elevation graph (§3.3)."""
        x, frame = tick_inputs(self._scene, cur, num_points=self.nets.num_points)
        with torch.no_grad():
            g = self.nets.goal.sample(x, self._generator)
            t_hat, _ = to_world(frame, g.t, g.r)                                         # (B, 3)
        t_hat = t_hat.numpy().astype(np.float64)
        for b in np.flatnonzero(need):
            klass = int(self._graph.class_at(t_hat[b][None, :2])[0])
            hint = {2: AnchorState.SITTING, 3: AnchorState.LYING}.get(klass, AnchorState.IDLE) \
                if self.cfg.loop.goal_state_from_map else AnchorState.IDLE
            try:
                goal = sample_goal(self._graph, cur.t[b], t_hat[b], hint, self._rng, self.cfg.goal)
            except (Unreachable, ValueError) as exc:
                self._events.append(f"body {b}: no goal could be sampled: {exc}; trying again in "
                                    f"{self.cfg.loop.replan_every} ticks")
                self._goal_status[b] = GoalStatus.NONE
                self._sample_wait[b] = self.cfg.loop.replan_every - 1
                continue
            self._accept(b, goal, goal.yaw)
            self._events.append(f"body {b}: sampled goal ({goal.t[0]:.2f}, {goal.t[1]:.2f}) {goal.state.name}")

    def _net_goals(self, cur: BodyState) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3) goal positions and (B, 6) goal rotations the networks see for the current bodies
        (no goal: stay; a near floor goal shown ``goal.approach_distance`` ahead)."""
        goal_t = np.where(np.isnan(self._goal_t), cur.t, self._goal_t)                 # no goal: stay
        active = np.array([s == GoalStatus.ACTIVE for s in self._goal_status])
        goal_t = approach_goal(cur.t, goal_t, active & self._goal_floor, self.cfg.goal.approach_distance)
        goal_r = np.where(np.isnan(self._goal_t[:, :1]), cur.r6, self._goal_r)
        return goal_t, goal_r

    def _inputs(self, cur: BodyState, goal_t: np.ndarray, goal_r: np.ndarray):
        """tick_inputs of the current scene: the prefetched ones when they were made from the same
        scene, bodies and goals (:meth:`_prefetch_inputs`), else computed now."""
        pre, self._prefetched = self._prefetched, None
        if pre is not None and pre[0] is self._scene and all(
                np.array_equal(a, b) for a, b in zip(pre[1], _key(cur, goal_t, goal_r))):
            return pre[2]
        return tick_inputs(self._scene, cur, goal_t, goal_r, num_points=self.nets.num_points)

    def _prefetch_inputs(self, timings: dict) -> None:
        """At the end of a tick: the inputs of the next tick's hypothesis, when it will hypothesise
        (``loop.prefetch_inputs``).  A new scene, goal or body before then makes :meth:`_inputs`
        compute them again, so the motion is the same either way."""
        if not self.cfg.loop.prefetch_inputs or self._hold_next():
            return
        if self._preparing is not None and self._preparing.finishes_next:
            return                                          # the next tick swaps a new scene in first
        t = time.perf_counter()
        cur = self._current()
        goal_t, goal_r = self._net_goals(cur)
        key = tuple(np.array(a, copy=True) for a in _key(cur, goal_t, goal_r))
        self._prefetched = (self._scene, key, tick_inputs(self._scene, cur, goal_t, goal_r,
                                                          num_points=self.nets.num_points))
        timings["perception"] += time.perf_counter() - t

    def _hypothesis_every(self) -> int:
        """Ticks per hypothesis: concatenation executes a whole route, DEMOS ``loop.hypothesis_every``
        frames, pure iterative one."""
        return {"concat": self.nets.route.horizon, "demos": self.cfg.loop.hypothesis_every}.get(self.method, 1)

    def _hold_next(self) -> bool:
        """Whether the next tick executes the buffer's next frame instead of hypothesising (a new
        goal makes DEMOS hypothesise at once)."""
        return (self._latent is not None and self._exec_index < self._hypothesis_every() - 1
                and not (self.method == "demos" and self._new_goal))

    def _replan(self, cur: BodyState) -> None:
        for b in range(self.batch):
            if self._goal_status[b] != GoalStatus.ACTIVE:
                self._routes[b] = None
                continue
            try:
                self._routes[b] = np.asarray(plan(self._graph, cur.t[b, :2], self._goal_t[b, :2]).points, np.float64)
            except Unreachable as exc:
                self._routes[b] = None
                if exc.kind == "disconnected":             # a person or a car cuts the way: wait as near as we can
                    try:
                        self._routes[b] = np.asarray(plan_towards(self._graph, cur.t[b, :2],
                                                                  self._goal_t[b, :2]).points, np.float64)
                        self._events.append(f"body {b}: the way to the goal is cut now ({exc}); walking to the "
                                            "nearest reachable point")
                        continue
                    except Unreachable:
                        pass
                self._events.append(f"body {b}: no route to the goal now ({exc}); following the networks")

    def _hypothesise(self, cur: BodyState, goal_t: np.ndarray, goal_r: np.ndarray, timings: dict) -> LatentMotion:
        """Ŝ_T in the world: RouteNet's route and PoseNet's poses for the current bodies and goals."""
        t0 = time.perf_counter()
        x, frame = self._inputs(cur, goal_t, goal_r)
        t1 = time.perf_counter()
        lp = self.cfg.loop
        status = np.array([int(s) for s in self._goal_status])
        floor = self._goal_floor & ~np.isnan(self._goal_t[:, 0]) & lp.route_to_goal
        max_len = route_length_limits(self.batch, self.nets.route.horizon, lp.max_speed, cur.t[:, :2],
                                      np.nan_to_num(self._goal_t[:, :2]),
                                      floor & (status == int(GoalStatus.ACTIVE)),
                                      floor & (status == int(GoalStatus.REACHED)), lp.goal_tolerance)
        with torch.no_grad():
            nets = self._tick_nets if lp.net_fast_path else self._tick_nets.eager
            t_hat, r_hat, out = nets(x, self._generator, torch.as_tensor(max_len))       # (B, K, 3), (B, K, 6), P̂
            tw, rw = to_world(frame, t_hat, r_hat)
        timings["perception"] += t1 - t0
        timings["networks"] += time.perf_counter() - t1
        r6 = np.asarray(rotations.matrix_to_rot6d(rotations.rot6d_to_matrix(rw.double().numpy())))  # orthonormal
        return LatentMotion(t=tw.double().numpy(), r6=r6, pose=out.pose.double().numpy(),
                            state_prob=out.state_prob.double().numpy(), phase=out.phase.double().numpy())

    def step(self) -> SynthesisFrame:
        """One tick: the execution frame of every body (see the module docstring)."""
        if self._scene is None or self._bodies is None:
            raise SynthesisError("step before reset: call reset(starts, cloud) first")
        timings = {"scene": 0.0, "perception": 0.0, "networks": 0.0, "blending": 0.0, "astar": 0.0}
        lp = self.cfg.loop
        self._advance_preparation(timings)
        cur = self._current()
        prev_exec = None if self._latent is None else self._latent.execution_frame()
        replan = self._plan_age >= lp.replan_every                                      # new graph, or periodic
        if replan and any(p is not None for p in self._pending):
            t = time.perf_counter()
            self._retry_refused(cur)
            timings["astar"] += time.perf_counter() - t
        need = np.array([s == GoalStatus.NONE for s in self._goal_status]) & (self._sample_wait <= 0)
        self._sample_wait = np.maximum(self._sample_wait - 1, 0)
        if need.any() and lp.sample_goals:
            t = time.perf_counter()
            self._sample_goals(cur, need)
            timings["networks"] += time.perf_counter() - t
        goal_t, goal_r = self._net_goals(cur)
        if self.method == "demos" and replan:
            t = time.perf_counter()
            self._replan(cur)
            timings["astar"] += time.perf_counter() - t
        self._plan_age = 1 if replan else self._plan_age + 1

        if self._hold_next():
            latent = self._latent.shifted(1)                                            # execute the next frame
            self._exec_index += 1
        else:
            hyp = self._hypothesise(cur, goal_t, goal_r, timings)
            self._hypothesis = hyp
            t = time.perf_counter()
            latent = blend(self._latent, hyp, self.cfg.blend) if self.method == "demos" else hyp   # S̈_T
            self._exec_index = 0
            self._new_goal = False
            timings["blending"] += time.perf_counter() - t
        if self.method == "demos" and any(r is not None for r in self._routes):
            t = time.perf_counter()
            latent = correct_route(latent, self._routes, self.cfg.route,
                                   start=None if prev_exec is None else prev_exec.t).latent
            timings["blending"] += time.perf_counter() - t

        latent = self._hold_diverged(latent, cur)
        e = latent.execution_frame()
        joints, body_pose = self.joints_of.joints_and_pose(e.t, e.r6, self._bodies.betas, e.pose)  # θp decoded once
        if lp.max_joint_step is not None and self._joints_prev is not None and prev_exec is not None:
            t = time.perf_counter()
            pose, joints, body_pose = limit_joint_step(self.joints_of, self._joints_prev, prev_exec.pose, e.t, e.r6,
                                                       self._bodies.betas, e.pose, lp.max_joint_step,
                                                       joints=joints, body_pose=body_pose)
            if pose is not e.pose:                                                      # frame 0 of S̈_T limited
                P = latent.pose.copy()
                P[:, 0] = pose
                latent = dataclasses.replace(latent, pose=P)
                e = latent.execution_frame()
            timings["blending"] += time.perf_counter() - t
        if self.method == "demos" and self._joints_prev is not None and prev_exec is not None:
            t = time.perf_counter()
            ns = self.cfg.no_skating
            off = no_skating_offset(self._joints_prev, joints, prev_exec.state, prev_exec.phase, e.state, e.phase,
                                    ns.kappa, ns.vertical, ns.stance_from, ns.max_drift)
            if ns.planted_margin is not None:
                off = off * anchor_on_floor(joints, e.state, e.phase, self._graph, self._foot_height,
                                            ns.planted_margin)[:, None]
            off = limit_offset_step(joints, self._joints_prev, off, lp.max_joint_step)
            latent = apply_offset(latent, off)
            joints = joints + off[:, None, :]
            e = latent.execution_frame()
            timings["blending"] += time.perf_counter() - t
        if self.cfg.grounding.enabled:
            g = self.cfg.grounding
            off = floor_offset(joints, e.state, e.phase, self._graph, self._foot_height, g.kappa, g.max_gap)
            off = limit_offset_step(joints, self._joints_prev, off, lp.max_joint_step)
            latent = apply_offset(latent, off)
            joints = joints + off[:, None, :]
            if g.upright_kappa > 0:
                Q = upright_rotation(latent.r6[:, 0], e.state, g.upright_kappa)           # (B, 3, 3)
                R = rotations.rot6d_to_matrix(latent.r6)                                  # (B, K, 3, 3)
                latent = dataclasses.replace(latent, r6=np.asarray(rotations.matrix_to_rot6d(Q[:, None] @ R)))
                t0 = latent.t[:, :1]                                                      # (B, 1, 3) pelvis
                joints = t0 + np.einsum("bij,bnj->bni", Q, joints - t0)                  # the same turn about it
            e = latent.execution_frame()
        self._latent = latent
        self._joints_prev = joints                       # the loop's own frame: what no-skating holds next tick
        if self.cfg.foot_lock.enabled:
            t = time.perf_counter()
            joints, body_pose = self._foot_lock.apply(joints, body_pose, e.r6, e.state, self._graph.height_at,
                                                      self._ball_height, lp.max_joint_step)
            timings["blending"] += time.perf_counter() - t
        self._check_goals(e.t)
        self._prefetch_inputs(timings)
        events, self._events = self._events, []
        frame = SynthesisFrame(tick=self._tick, stamp=self._t0 + self._tick / lp.rate_hz,
                               t=e.t.copy(), r6=e.r6.copy(), latent=e.pose[:, :32].copy(), hand=e.pose[:, 32:].copy(),
                               body_pose=body_pose, betas=self._bodies.betas.copy(),
                               joints=joints, state=e.state.copy(), phase=e.phase.copy(), goal_t=self._goal_t.copy(),
                               goal_status=list(self._goal_status), plan_t=latent.t.copy(), events=events,
                               timings=timings)
        self._tick += 1
        return frame

    def _hold_diverged(self, latent: LatentMotion, cur: BodyState) -> LatentMotion:
        """Bodies whose execution frame jumps more than ``loop.max_step`` from the current body (or
        leaves the scene) keep the previous buffer -- they stand still -- and the event says so."""
        step = np.linalg.norm(latent.t[:, 0] - cur.t, axis=-1)                          # (B,) m this tick
        bad = ~(step <= self.cfg.loop.max_step)
        if not bad.any():
            return latent
        for b in np.flatnonzero(bad):
            self._events.append(f"body {b}: diverged (the next frame is {step[b]:.3g} m away); held at its last frame")
        held = self._latent if self._latent is not None else self._static(cur)
        return latent.select(~bad, held)

    def _static(self, cur: BodyState) -> LatentMotion:
        """K frames of the current bodies standing still (idle)."""
        B, K = len(cur), self.nets.route.horizon
        rep = lambda a: np.repeat(np.asarray(a, np.float64)[:, None], K, axis=1)  # noqa: E731 (B, K, ...)
        prob = np.zeros((B, K, NUM_STATES))
        prob[..., int(AnchorState.IDLE)] = 1.0
        return LatentMotion(t=rep(cur.t), r6=rep(cur.r6), pose=rep(np.concatenate([cur.latent, cur.hand], 1)),
                            state_prob=prob, phase=rep(cur.phase))

    def _check_goals(self, t: np.ndarray) -> None:
        lp = self.cfg.loop
        for b in range(self.batch):
            if self._goal_status[b] != GoalStatus.ACTIVE:
                continue
            if np.linalg.norm(t[b, :2] - self._goal_t[b, :2]) <= lp.goal_tolerance:
                self._events.append(f"body {b}: goal reached at tick {self._tick}")
                if lp.on_goal == "next":
                    self._goal_status[b] = GoalStatus.NONE
                    self._goal_t[b] = np.nan
                else:
                    self._goal_status[b] = GoalStatus.REACHED
                self._routes[b] = None
                self._new_goal = True            # a new hypothesis at once, towards the goal itself
