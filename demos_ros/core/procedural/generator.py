"""Scene-aware motion programs: idle, walk, sit, lie, chained into one record.

:class:`MotionGenerator` holds the body model and configuration and turns a
scene and a seed into a :class:`~demos_ros.core.record.MotionRecord` (its
procedural ground truth in ``record.labels``):

1. sample a body shape (betas) and measure its :class:`Skeleton`;
2. pick a program (``walk``: wander between free floor points; ``sit``:
   walk to a reachable seat, turn, sit, sit still, stand up; ``lie``: walk
   to a bed side, sit on the edge, lie down, lie still, get up; ``auto``:
   one of those the scene allows) with idle phases between activities;
3. build the tracks (each starts exactly where the previous one ended, so
   the motion is continuous), solve the legs by IK, convert to SMPL-X;
4. check every frame against the scene SDF with the body model and lift
   the body where a seated or lying pose sinks deeper than
   ``max_penetration`` into furniture.

Everything is drawn from ``np.random.default_rng(seed)``: the same scene,
seed and configuration give the same motion.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d, maximum_filter1d

from demos_ros.core import rotations
from demos_ros.core.body.model import BodyModel
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.body.sequence import forward_frames
from demos_ros.core.constants import FPS, NUM_BETAS, NUM_HAND_PCA
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.lie import fit_lying, lie_down_track, lie_idle_track
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.sit import fit_seated, reverse, seated_frame, sit_down_track, sit_idle_track
from demos_ros.core.procedural.skeleton import Skeleton
from demos_ros.core.procedural.stand import Stand, idle_track, stand_at, standing_frame
from demos_ros.core.procedural.stand_up import stand_up_track
from demos_ros.core.procedural.style import GaitStyle, sample_style
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.walk import WalkError, max_speed, walk_track
from demos_ros.core.record import MotionRecord, ProceduralLabels, motion_kind, phase_steps, segment_goal_frames
from demos_ros.core.states.anchor_state import AnchorState
from demos_ros.core.states.annotation import AnnotationConfig
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.planner import NoPathError, Planner
from demos_ros.core.world.scene import Scene
from demos_ros.core.world.sdf import build_sdf
from demos_ros.core.world.semantics import SceneSemantics, build_semantics, main_component

log = logging.getLogger(__name__)

PROGRAMS = ("auto", "walk", "sit", "lie")
#: m, the penetration fix lifts a body at most this much (more would break its contacts)
MAX_LIFT = 0.03
#: hand PCA coefficients of relaxed, slightly curled hands (component 0 = curl)
RELAXED_HANDS = np.zeros((2, NUM_HAND_PCA))
RELAXED_HANDS[:, 0] = 1.0


class MotionGenerationError(RuntimeError):
    """No motion of the requested program fits this scene (e.g. no reachable seat)."""


class NoFurnitureError(MotionGenerationError):
    """The scene has no seat (program ``sit``) or no bed (program ``lie``) at all."""


class NoUsableFurnitureError(MotionGenerationError):
    """The scene has seats or beds, but none is reachable or none fits this body."""


@dataclass
class SceneContext:
    """What the generator needs about one scene (build once, reuse for many motions)."""

    scene: Scene
    semantics: SceneSemantics
    planner: Planner
    distance: Callable[[np.ndarray], np.ndarray]   # signed scene distance (N, 3) -> (N,)
    wide: Optional[Planner] = None                 # planner with the arm-swing clearance

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Free distance (N,) around floor points (N, 2), m (0 off the grid)."""
        if not hasattr(self, "_clear"):
            self._clear = self.semantics.grid.clearance()
        g = self.semantics.grid
        ij = g.cell_of(xy)
        ok = g.inside(ij)
        out = np.zeros(len(ij))
        out[ok] = self._clear[ij[ok, 0], ij[ok, 1]]
        return out

    @classmethod
    def build(cls, scene: Scene, world_cfg: WorldConfig = WorldConfig(), sdf=None,
              walk_radius: float = 0.33) -> "SceneContext":
        """Semantics, planners and SDF (``sdf``: an SDFGrid or callable; built when None).

        Walks are planned with ``walk_radius`` of clearance first (a walker's
        swinging hands reach ~0.3 m from the pelvis) and with the world's
        body radius where the wide planner finds no path to the goal.
        """
        if sdf is None:
            sdf = build_sdf(scene, world_cfg.sdf)
        dist = sdf.distance if hasattr(sdf, "distance") else sdf
        sem = build_semantics(scene, world_cfg.grid, world_cfg.planner.snap_radius)
        planner = Planner(sem.grid, world_cfg.grid.body_radius, world_cfg.planner)
        wide = Planner(sem.grid, max(walk_radius, world_cfg.grid.body_radius), world_cfg.planner)
        return cls(scene, sem, planner, dist, wide)


class MotionGenerator:
    """Procedural human motion in scenes (see the module docstring)."""

    def __init__(self, model: BodyModel, cfg: MotionConfig = MotionConfig(),
                 contact: AnnotationConfig = AnnotationConfig()):
        self.model = model
        self.cfg = cfg
        #: the annotation's contact thresholds: planned seat/bed/back contacts become
        #: ground-truth anchors by the same contact_distance / contact_speed
        self.contact = contact
        self.parts = part_vertex_ids(model)

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "MotionGenerator":
        """Body model, section ``motion`` (``overrides``: its keys) and the annotation's
        contact thresholds, all from the same config files (see :mod:`demos_ros.core.config`)."""
        return cls(BodyModel.from_config(paths), MotionConfig.from_config(paths, **overrides),
                   AnnotationConfig.from_config(paths))

    # ------------------------------------------------------------- sampling
    def sample_betas(self, rng: np.random.Generator) -> np.ndarray:
        c = self.cfg
        return np.clip(rng.normal(0.0, c.betas_std, self.model.num_betas), -c.betas_clip, c.betas_clip)

    def betas_for_stature(self, stature: float) -> np.ndarray:
        """Betas (num_betas,) of a body ``stature`` m tall (rest mesh height): the first
        shape coefficient, interpolated over a sweep of it, the others 0."""
        b0 = np.linspace(-5.0, 5.0, 11)
        B = np.zeros((len(b0), self.model.num_betas))
        B[:, 0] = b0
        with torch.no_grad():
            out = self.model.forward_smplx(torch.as_tensor(B, dtype=torch.float32),
                                           torch.zeros(len(b0), 63), torch.zeros(len(b0), 2, 45))
        v = out.vertices.numpy()                                          # (11, V, 3) SMPL-X frame, y up
        h = v[..., 1].max(1) - v[..., 1].min(1)                           # (11,) statures
        order = np.argsort(h)
        if not h[order[0]] <= stature <= h[order[-1]]:
            raise MotionGenerationError(f"stature {stature} m is outside the {h.min():.2f}-{h.max():.2f} m "
                                        "this body model spans with its first shape coefficient")
        out_b = np.zeros(self.model.num_betas)
        out_b[0] = np.interp(stature, h[order], b0[order])
        return out_b

    def _free_points(self, ctx: SceneContext) -> np.ndarray:
        """Centres of the largest free region (with the walking clearance where there is one)."""
        free = ctx.wide.free if ctx.wide is not None and ctx.wide.free.sum() > 20 else ctx.planner.free
        labels = main_component(free)
        counts = np.bincount(labels.ravel())
        counts[0] = 0
        if counts.max() == 0:
            raise MotionGenerationError(f"scene {ctx.scene.scene_id} has no free floor for a walker")
        cells = np.argwhere(labels == int(np.argmax(counts)))
        return ctx.semantics.grid.cell_center(cells)

    # ------------------------------------------------------------- building
    def _walk(self, sk, ctx, stand: Stand, goal_xy, rng, end_yaw=None, tail=None, style: GaitStyle | None = None):
        """Walk from ``stand`` to ``goal_xy`` (plus a straight ``tail`` point); (track, stand)."""
        start = stand.pelvis_xy(sk)
        path = ctx.wide.try_plan(start, goal_xy) if ctx.wide is not None else None
        if path is None or np.linalg.norm(path.points[-1] - np.asarray(goal_xy)) > 0.05:
            path = ctx.planner.plan(start, goal_xy)
        pts = np.vstack([start[None], path.points[1:]])
        z = np.concatenate([[stand.floor], path.z[1:]])
        if tail is not None:
            pts = np.vstack([pts, np.asarray(tail, dtype=np.float64)[None]])
            z = np.concatenate([z, z[-1:]])
        z = np.nan_to_num(z, nan=stand.floor)
        lo, hi = self.cfg.speed_range
        speed = rng.uniform(lo, max(lo, min(hi, max_speed(self.cfg))))   # within the joint-step cap
        return walk_track(sk, self.cfg, stand, pts, z, speed, end_yaw, int(rng.integers(2)),
                          floor_fn=ctx.semantics.grid.floor_height, clearance_fn=ctx.clearance_at,
                          style=style)

    def _program(self, sk, ctx: SceneContext, program: str, rng,
                 style: GaitStyle | None = None) -> tuple[list, list]:
        cfg = self.cfg
        free = self._free_points(ctx)
        seats = [s for s in ctx.semantics.seats if s.reachable]
        beds = [(b, k) for b in ctx.semantics.beds for k, ok in enumerate(b.reachable) if ok]
        if program == "auto":
            options = ["walk"] + ["sit"] * bool(seats) * 2 + ["lie"] * bool(beds) * 2
            program = options[int(rng.integers(len(options)))]
        sid = ctx.scene.scene_id
        if program == "sit" and not ctx.semantics.seats:
            raise NoFurnitureError(f"scene {sid} has no seat (chair, sofa, bench): generate program 'walk' "
                                   "or 'lie' here, or use scenes with seats (world.room.chairs / sofas)")
        if program == "sit" and not seats:
            raise NoUsableFurnitureError(f"scene {sid} has {len(ctx.semantics.seats)} seat(s) but none is "
                                         "reachable from the free floor: generate program 'walk' here")
        if program == "lie" and not ctx.semantics.beds:
            raise NoFurnitureError(f"scene {sid} has no bed: generate program 'walk' or 'sit' here, or use "
                                   "scenes with a bed (world.room.beds)")
        if program == "lie" and not beds:
            raise NoUsableFurnitureError(f"scene {sid} has {len(ctx.semantics.beds)} bed(s) but no long side "
                                         "of one is reachable from the free floor: generate program 'walk' "
                                         "or 'sit' here")
        floor = 0.0
        for _ in range(50):
            p0 = free[int(rng.integers(len(free)))]
            fz = ctx.semantics.grid.floor_height(p0[None])[0]
            if np.isfinite(fz):
                floor = float(fz)
                break
        stand = stand_at(sk, p0, float(rng.uniform(-np.pi, np.pi)), floor)
        tracks: list[Track] = []
        names: list[tuple[str, int]] = []

        def add(name, tr):
            tracks.append(tr)
            names.append((name, len(tr)))

        add("idle", idle_track(sk, cfg, stand, rng.uniform(*cfg.idle_duration), rng))
        if program == "walk":
            for _ in range(2):
                for _try in range(20):
                    g = free[int(rng.integers(len(free)))]
                    if np.linalg.norm(g - stand.pelvis_xy(sk)) > 2.0:
                        break
                tr, stand = self._walk(sk, ctx, stand, g, rng, style=style)
                add("walk", tr)
                add("idle", idle_track(sk, cfg, stand, rng.uniform(*cfg.idle_duration), rng))
            return tracks, names
        if program == "sit":
            seated, seat = None, None
            for k in rng.permutation(len(seats)):
                seat = seats[int(k)]
                near = self._near_primitives(ctx, np.asarray(seat.position[:2]), 1.6)
                seated = fit_seated(self.model, sk, self.parts, seat.position[:2], seat.height, seat.yaw,
                                    self._floor_at(ctx, seat.approach), near)
                if seated.usable(self.contact.contact_distance):
                    break
                seated = None
            if seated is None:
                raise NoUsableFurnitureError(f"scene {sid}: none of its {len(seats)} reachable seat(s) fits "
                                             "this body (seated pose penetrates or does not rest on the seat): "
                                             "try another seed (body shape) or program 'walk'")
            tr, stand = self._walk(sk, ctx, stand, seat.approach, rng, end_yaw=seat.yaw,
                                   tail=seated.stand.pelvis_xy(sk), style=style)
            add("walk", tr)
            down = sit_down_track(sk, cfg, seated, rng.uniform(*cfg.sit_duration), self.contact)
            add("sit_down", down)
            add("sit_idle", sit_idle_track(sk, cfg, seated, rng.uniform(*cfg.sit_idle_duration), rng))
            up, stand = self._stand_up(sk, seated, rng)
            add("stand_up", up)
            add("idle", idle_track(sk, cfg, stand, rng.uniform(*cfg.idle_duration), rng))
            return tracks, names
        # lie: sit on the edge of a bed (a side the body fits), lie down, get up
        fit = None
        for k in rng.permutation(len(beds)):
            bed, side = beds[int(k)]
            approach, yaw, near, seated = self.bed_edge_pose(sk, ctx, bed, side)
            if seated.usable(self.contact.contact_distance):
                fit = (bed, approach, yaw, near, seated)
                break
        if fit is None:
            raise NoUsableFurnitureError(f"scene {sid}: no reachable edge of its {len(ctx.semantics.beds)} "
                                         "bed(s) fits this body (the seated pose on the edge penetrates or "
                                         "does not rest on the mattress): try another seed (body shape) "
                                         "or program 'walk' or 'sit'")
        bed, approach, yaw, near, seated = fit
        lying = fit_lying(self.model, sk, self.parts, bed, seated, near)
        tr, stand = self._walk(sk, ctx, stand, approach, rng, end_yaw=yaw, tail=seated.stand.pelvis_xy(sk),
                               style=style)
        add("walk", tr)
        down = sit_down_track(sk, cfg, seated, rng.uniform(*cfg.sit_duration), self.contact)
        add("sit_down", down)
        add("sit_idle", sit_idle_track(sk, cfg, seated, 0.5, rng))
        lie = lie_down_track(self.model, sk, cfg, seated, lying, rng.uniform(*cfg.lie_duration), self.parts,
                             self.contact)
        add("lie_down", lie)
        add("lie_idle", lie_idle_track(sk, cfg, lying, rng.uniform(*cfg.lie_idle_duration), rng))
        add("get_up", reverse(lie, seated_frame(sk, seated)))
        add("sit_idle", sit_idle_track(sk, cfg, seated, 0.5, rng))
        up, stand = self._stand_up(sk, seated, rng)
        add("stand_up", up)
        add("idle", idle_track(sk, cfg, stand, rng.uniform(*cfg.idle_duration), rng))
        return tracks, names

    def _stand_up(self, sk, seated, rng) -> tuple[Track, Stand]:
        """Sit-to-stand from ``seated`` with a sampled duration and peak lean; (track, stand)."""
        c = self.cfg
        return stand_up_track(sk, c, seated, rng.uniform(*c.stand_up_duration), rng.uniform(*c.stand_up_lean_deg),
                              self.contact)

    def bed_edge_pose(self, sk: Skeleton, ctx: SceneContext, bed, side: int):
        """Seated pose on the middle of long side ``side`` of ``bed``, facing out:
        (approach point (2,), yaw, primitives near the bed, :class:`SeatedPose`)."""
        approach = np.asarray(bed.approach[side])
        c = np.asarray(bed.center[:2])
        out = approach - c
        out /= np.linalg.norm(out)
        yaw = float(np.arctan2(out[1], out[0]))                 # sit on the edge facing out
        edge_xy = c + out * (0.5 * bed.size[1] - 0.12)
        near = self._near_primitives(ctx, c, 0.5 * bed.size[0] + 1.0)
        seated = fit_seated(self.model, sk, self.parts, edge_xy, bed.height, yaw,
                            self._floor_at(ctx, approach), near)
        return approach, yaw, near, seated

    @staticmethod
    def _floor_at(ctx, xy) -> float:
        z = ctx.semantics.grid.floor_height(np.asarray(xy, dtype=np.float64)[None])[0]
        return float(z) if np.isfinite(z) else 0.0

    @staticmethod
    def _near_primitives(ctx, xy, radius: float) -> list:
        out = []
        for o in ctx.scene.objects:
            if o.walkable:
                continue
            for p in o.parts:
                if np.linalg.norm(np.asarray(p.center[:2]) - xy) < radius + 0.5 * max(p.size[:2]):
                    out.append(p)
        return out

    # ------------------------------------------------------------ main API
    def generate(self, ctx: SceneContext, seed: int, program: str = "auto",
                 betas: Optional[np.ndarray] = None, fix_penetration: bool = True) -> MotionRecord:
        """One motion in ``ctx``'s scene from ``seed`` (see the module docstring)."""
        if program not in PROGRAMS:
            raise ValueError(f"program must be one of {PROGRAMS}, got {program!r}")
        rng = np.random.default_rng(seed)
        b = self.sample_betas(rng) if betas is None else np.asarray(betas, dtype=np.float64)
        sk = Skeleton.from_model(self.model, b, self.parts)
        # the walker's style, from its own stream (the scene choices stay those of the seed)
        style = sample_style(self.cfg, np.random.default_rng([int(seed), 9]))
        for attempt in range(5):
            try:
                tracks, names = self._program(sk, ctx, program, rng, style)
                break
            except (NoPathError, WalkError) as exc:
                log.debug("motion seed %d attempt %d: %s", seed, attempt, exc)
            except MotionGenerationError as exc:
                if program != "auto":
                    raise
                log.debug("motion seed %d: %s; walking instead", seed, exc)
                tracks, names = self._program(sk, ctx, "walk", rng, style)
                break
        else:
            raise MotionGenerationError(f"scene {ctx.scene.scene_id}, seed {seed}: no plannable program")
        track = Track.concat(tracks)
        body_pose, knee = self._solve(track, sk)
        if fix_penetration:
            track, body_pose, knee = self._fix_penetration(track, body_pose, knee, sk, ctx, names)
        return self._record(track, body_pose, knee, sk, ctx, seed, names)

    @staticmethod
    def _solve(track: Track, sk: Skeleton) -> tuple[np.ndarray, np.ndarray]:
        """Legs by IK: (SMPL-X body pose (T, 21, 3) float64, knee flexion (T, 2))."""
        local, knee = solve_track(track, sk)
        return to_smplx_body_pose(local).astype(np.float64), knee

    @staticmethod
    def _hands(T: int) -> np.ndarray:
        """(T, 2, 12) relaxed hand PCA coefficients."""
        return np.broadcast_to(RELAXED_HANDS, (T, 2, NUM_HAND_PCA)).copy()

    def _record(self, track: Track, body_pose: np.ndarray, knee: np.ndarray, sk: Skeleton, ctx, seed: int,
                names) -> MotionRecord:
        T = len(track)
        segs, a = [], 0
        for n, k in names:
            segs.append((n, a, k))
            a += k
        state = track.states.astype(np.int8)
        phase = track.phase.astype(np.float32)
        return MotionRecord(t=track.t, r6=rotations.matrix_to_rot6d(track.R), betas=sk.betas[:NUM_BETAS],
                            body_pose=body_pose, hand_pca=self._hands(T), state=state, phase=phase,
                            omega=phase_steps(phase, state), goal_frame=segment_goal_frames(segs, T),
                            fps=FPS, kind=motion_kind(state, segs),
                            labels=ProceduralLabels(contact=track.contact.copy(), knee=knee, segments=tuple(segs),
                                                    scene_id=ctx.scene.scene_id, seed=int(seed)))

    def penetration_depth(self, track: Track, body_pose: np.ndarray, sk: Skeleton, ctx: SceneContext,
                          frames=None, stride: int = 2) -> np.ndarray:
        """Per frame (len(frames),) deepest vertex depth inside the scene (every ``stride``-th vertex).

        The body-model pass runs on the track's own float64 arrays (``body_pose (T, 21, 3)``).
        """
        out = forward_frames(self.model, track.t, track.R, sk.betas, body_pose, self._hands(len(track)),
                             frames=frames)
        V = out["vertices"][:, ::stride]
        T, N, _ = V.shape
        d = np.asarray(ctx.distance(V.reshape(-1, 3).astype(np.float64))).reshape(T, N)
        return np.maximum(-d, 0.0).max(1)

    def _fix_penetration(self, track: Track, body_pose: np.ndarray, knee: np.ndarray, sk, ctx,
                         names) -> tuple[Track, np.ndarray, np.ndarray]:
        """Lift seated/lying frames whose vertices sink deeper than ``max_penetration``.

        Only the frames of sit and lie segments are checked (walks follow the
        planner's clearance, standing feet rest on the floor), every second
        one (the lift is spread over neighbouring frames anyway); later
        passes re-check only the lifted frames.  Returns the lifted track
        with its body pose and knee flexion.
        """
        cfg = self.cfg
        T = len(track)
        movable = np.zeros(T, bool)
        a = 0
        for name, k in names:
            if name.startswith(("sit", "stand_up", "lie", "get_up")):
                movable[a:a + k] = True
            a += k
        lift = np.zeros(T)
        frames = np.flatnonzero(movable)[::2]
        tr = track
        for _ in range(3):
            if len(frames) == 0:
                break
            depth = np.zeros(T)
            depth[frames] = self.penetration_depth(tr, body_pose, sk, ctx, frames, stride=3)
            excess = np.where(depth > cfg.max_penetration, depth - cfg.max_penetration * 0.5, 0.0)
            if not excess.any():
                break
            add = gaussian_filter1d(maximum_filter1d(excess, 9), 2.0) * movable
            log.debug("penetration fix: lifting %d frames by up to %.3f m", int((add > 1e-4).sum()), add.max())
            lift = np.minimum(lift + add, MAX_LIFT)
            tr = Track(**{k: v.copy() for k, v in track.__dict__.items()})
            tr.t[:, 2] += lift
            body_pose, knee = self._solve(tr, sk)
            frames = np.flatnonzero(add > 1e-4)[::2]
        return tr, body_pose, knee
