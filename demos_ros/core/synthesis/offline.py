"""Offline synthesis: a whole motion in a scene, from a scenario preset, a procedural room or a cloud file.

    source = scenario_source("person_crossing", seed=0)          # or room_source(seed), cloud_source(points, ...)
    result = synthesise(source, nets, body_model, cfg, seconds=20, method="demos", seed=0)
    result.record        # MotionRecord of the executed frames (the unified record)
    result.summary       # dict: goal reached, time to goal, per-tick timings, events

:func:`synthesise` runs a :class:`~demos_ros.core.synthesis.synthesiser.Synthesiser` tick
by tick, feeding it the source's cloud every ``cloud_every`` ticks (a dynamic scene's moving
people and vehicles appear in those clouds) and the source's goal changes; the command line
(:mod:`demos_ros.core.synthesis.cli`) writes the record, an MP4 and the summary.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from demos_ros.core.body.model import BodyModel
from demos_ros.core.nets.bundle import Networks
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pedestrian import Pedestrians
from demos_ros.core.record import MotionRecord, phase_steps
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.elevation_graph import ElevationGraph, ElevationGraphConfig, plan
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisFrame, Synthesiser
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.planner import NoPathError
from demos_ros.core.world.scan import sample_scan
from demos_ros.core.world.scene import Scene
from demos_ros.core.world.scenarios import WITH_PEOPLE, build_scenario

__all__ = ["SceneSource", "SynthesisResult", "cloud_source", "room_source", "scenario_source", "synthesise"]


@dataclass
class SceneSource:
    """Where a motion is synthesised: the cloud at a time, the start, the goal at a time."""

    name: str
    cloud_at: Callable[[float], np.ndarray]               # t (s) -> (N, 3) float32 cloud
    start: tuple[float, float, float]                     # x, y, yaw on the floor
    goal_at: Callable[[float], Optional[tuple]]           # t (s) -> (x, y[, yaw]) or None (GoalNet samples)
    static_points: Optional[np.ndarray] = None            # (N, 3) the static part (for pictures)
    obstacles: list = field(default_factory=list)         # moving obstacles (world.dynamic), for metrics
    scene: Optional[Scene] = None                         # the procedural scene (its SDF), for metrics


def cloud_source(points: np.ndarray, start, goal=None, name: str = "cloud") -> SceneSource:
    """A static cloud (N, 3) with a start (x, y, yaw) and an optional goal (x, y[, yaw])."""
    pts = np.ascontiguousarray(points, np.float32)
    return SceneSource(name, lambda t: pts, tuple(float(v) for v in start),
                       lambda t: None if goal is None else tuple(goal), pts)


def far_apart(points: np.ndarray, graph_cfg: ElevationGraphConfig, seed: int, start=None, goal=None,
              name: str = "the cloud") -> tuple[tuple, tuple]:
    """A start (x, y, yaw) and a goal (x, y) far apart in the largest walkable region of the
    elevation graph of ``points`` (the graph the synthesiser plans on), facing along the route."""
    z_floor = float(np.percentile(points[:, 2], 2))
    lo, hi = np.percentile(points[:, :2], 0.1, axis=0) - 0.5, np.percentile(points[:, :2], 99.9, axis=0) + 0.5
    graph = ElevationGraph.build(points, (lo + hi) / 2, z_floor, graph_cfg, bounds=(lo, hi))
    comp = graph.component[graph.component >= 0]
    if comp.size == 0:
        raise NoPathError(f"{name}: no walkable floor in the scan; pass --start and --goal")
    big = np.bincount(comp).argmax()
    cells = np.argwhere(graph.component == big)                               # (F, 2)
    rng = np.random.default_rng(seed)
    xy = graph.centre(cells[rng.choice(len(cells), min(64, len(cells)), replace=False)])   # (S, 2)
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)                       # (S, S)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    route = plan(graph, xy[i], xy[j])
    first = route.points[min(3, len(route.points) - 1)] - route.points[0]
    yaw = float(np.arctan2(first[1], first[0]))
    return ((float(xy[i, 0]), float(xy[i, 1]), yaw) if start is None else start,
            (float(xy[j, 0]), float(xy[j, 1])) if goal is None else goal)


def room_source(seed: int, cfg: WorldConfig = WorldConfig(), kind: str = "room", start=None, goal=None,
                graph_cfg: ElevationGraphConfig = ElevationGraphConfig()) -> SceneSource:
    """A procedural scene (scanned like a sensor would) with a start and a goal far apart in its
    largest walkable region (:func:`far_apart`, for ``seed``) unless given."""
    scene = generate_scene(seed, kind, cfg)
    pts = sample_scan(scene, cfg.scan, seed=seed).points.astype(np.float32)
    if start is None or goal is None:
        start, goal = far_apart(pts, graph_cfg, seed, start, goal, scene.scene_id)
    src = cloud_source(pts, start, goal, name=scene.scene_id)
    src.scene = scene
    return src


def scenario_source(name: str, seed: int = 0, cfg: WorldConfig = WorldConfig(),
                    body_model: Optional[BodyModel] = None) -> SceneSource:
    """A dynamic scenario preset of :mod:`demos_ros.core.world.scenarios` (people walk the procedural gait)."""
    people = None
    if name in WITH_PEOPLE:
        people = Pedestrians(body_model or BodyModel.from_config(), MotionConfig(), cfg.dynamic.density)
    sc = build_scenario(name, seed, cfg, people=people)
    static = sample_scan(sc.scene, cfg.scan, seed=seed).points.astype(np.float32)
    dyn = sc.dynamic(static)
    return SceneSource(name, dyn.cloud_at, sc.start, sc.goal_at, static, list(sc.obstacles), sc.scene)


@dataclass
class SynthesisResult:
    """A synthesised motion: its record, its frames, what happened."""

    record: MotionRecord
    frames: list[SynthesisFrame]
    summary: dict


def synthesise(source: SceneSource, nets: Networks, body_model: BodyModel, cfg: SynthesisConfig = SynthesisConfig(),
               seconds: float = 20.0, method: str = "demos", seed: int = 0, cloud_every: int = 3,
               progress: Optional[Callable[[int, int], None]] = None) -> SynthesisResult:
    """Synthesise ``seconds`` of motion for one body in ``source`` (see the module docstring)."""
    synth = Synthesiser(nets, body_model, cfg, method=method, seed=seed)
    ticks = int(round(seconds * cfg.loop.rate_hz))
    synth.reset(np.asarray([source.start]), source.cloud_at(0.0))
    goal = source.goal_at(0.0)
    refusals = []
    if goal is not None:
        reasons = synth.set_goal([goal])
        refusals += [r for r in reasons if r]
    frames: list[SynthesisFrame] = []
    tick_s = []
    first_goal = goal
    reached_at = None
    for k in range(ticks):
        t = k / cfg.loop.rate_hz
        cloud = source.cloud_at(t) if k and k % cloud_every == 0 else None    # the sensor's part: not timed
        start = time.perf_counter()
        if cloud is not None:
            synth.update_scene(cloud, t)
        g = source.goal_at(t)
        if g is not None and g != goal:
            goal = g
            refusals += [r for r in synth.set_goal([goal]) if r]
        f = synth.step()
        tick_s.append(time.perf_counter() - start)
        frames.append(f)
        if reached_at is None and f.goal_status[0] == GoalStatus.REACHED:
            reached_at = t
        if progress is not None:
            progress(k + 1, ticks)
    T = len(frames)
    stack = lambda name: np.stack([getattr(f, name)[0] for f in frames])  # noqa: E731
    state = stack("state").astype(np.int8)
    phase = stack("phase").astype(np.float32)
    record = MotionRecord(t=stack("t").astype(np.float32), r6=stack("r6").astype(np.float32),
                          betas=frames[0].betas[0].astype(np.float32),
                          body_pose=stack("body_pose").astype(np.float32),
                          hand_pca=stack("hand").reshape(T, 2, 12).astype(np.float32), state=state, phase=phase,
                          omega=phase_steps(phase, state), body_latent=stack("latent").astype(np.float32),
                          fps=cfg.loop.rate_hz, kind="mixed", joints=stack("joints").astype(np.float32))
    parts = {k: np.array([f.timings[k] for f in frames]) for k in frames[0].timings}
    ms = lambda a: {"p50": float(np.percentile(a, 50) * 1e3), "p99": float(np.percentile(a, 99) * 1e3)}  # noqa: E731
    summary = {"source": source.name, "method": method, "seed": seed, "seconds": seconds, "ticks": T,
               "start": list(source.start), "goal": None if first_goal is None else list(first_goal),
               "final_goal": None if np.isnan(frames[-1].goal_t[0]).any() else frames[-1].goal_t[0].tolist(),
               "goal_reached": reached_at is not None, "time_to_goal_s": reached_at,
               "final_distance_to_goal_m": None if np.isnan(frames[-1].goal_t[0]).any() else
               float(np.linalg.norm(frames[-1].t[0, :2] - frames[-1].goal_t[0, :2])),
               "refused_goals": refusals, "events": [e for f in frames for e in f.events],
               "tick_ms": ms(np.array(tick_s)), "parts_ms": {k: ms(v) for k, v in parts.items()},
               "states": np.bincount(state.clip(0), minlength=4).tolist()}
    return SynthesisResult(record, frames, summary)
