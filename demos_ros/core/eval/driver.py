"""Evaluation driver: every metric of :mod:`demos_ros.core.eval` over ground truth vs predictions.

    acc = EvalAccumulator(cfg)                        # EvalConfig.from_config() at the entry point
    for gt, pred, start, sdf in batches:              # MotionArrays, MotionArrays, StartBodies, scene distance
        acc.add(evaluate_batch(gt, pred, start, cfg, sdf))
    result = acc.result()                             # EvalResult
    print(format_table([("Ours", result)]))          # markdown, the paper's column order

:func:`evaluate` does the same for one in-memory batch.  The inputs are
plain arrays (what a network or a dataset gives, :class:`MotionArrays`), with
the bodies already computed (:func:`motion_bodies` runs the body model over
(B, K) frames in chunks).  Nothing here knows the networks.

What each value means, with units and conventions:
:mod:`~demos_ros.core.eval.reconstruction` (Transl, Orient, Pose L1, MPJPE,
MPVPE), :mod:`~demos_ros.core.eval.physical` (Contact, Non-collision, foot
skating, joint step), :mod:`~demos_ros.core.eval.frechet` (FD) and
:mod:`~demos_ros.core.eval.diversity` (APD).  The physical metrics and the
joint step are properties of the *prediction* alone: evaluating the ground
truth against itself gives the ground truth's own values (the P-GT row).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence, Union

import numpy as np
import torch

from demos_ros.core.body.model import BodyModel, BodyParams, PosePrior
from demos_ros.core.constants import FPS, NUM_BODY_JOINTS, NUM_JOINTS, ROT6D_DIM
from demos_ros.core.eval import diversity, frechet, physical, reconstruction
from demos_ros.core.eval.checks import EvalInputError, as_array
from demos_ros.core.eval.config import EvalConfig

__all__ = ["MotionArrays", "StartBodies", "BatchMetrics", "EvalResult", "EvalAccumulator", "DiversityResult",
           "evaluate", "evaluate_batch", "evaluate_diversity", "format_table", "motion_bodies", "SceneDistance"]

#: A scene's signed distance: a callable (N, 3) -> (N,), one for the whole batch or one per sample.
SceneDistance = Union[Callable[[np.ndarray], np.ndarray], Sequence[Callable[[np.ndarray], np.ndarray]]]

#: Joints of the kinetic features: the pelvis and the 21 body joints (fingers and face left out).
KINETIC_JOINTS = slice(0, 1 + NUM_BODY_JOINTS)

POSE_SPACES = ("latent", "axis-angle")


@dataclass(frozen=True)
class MotionArrays:
    """B motions of K frames, recorded or hypothesised, with their bodies.

    ``pose`` is the pose parameter vector Pose L1 and the FD features use:
    θp (B, K, 32) for the paper's column (``pose_space="latent"``), or the
    21 x 3 axis-angle body pose flattened to (B, K, 63) when no pose prior is
    at hand (``"axis-angle"``, rad).  ``vertices`` may be None: then MPVPE,
    Contact and Non-collision are not computed.
    """

    t: np.ndarray                        # (B, K, 3) world pelvis, m
    r6: np.ndarray                       # (B, K, 6) world root orientation, 6-D
    pose: np.ndarray                     # (B, K, P) pose parameters
    joints: np.ndarray                   # (B, K, 55, 3) world SMPL-X joints, m
    vertices: Optional[np.ndarray] = None  # (B, K, V, 3) world vertices, m
    pose_space: str = "latent"

    def __post_init__(self) -> None:
        t = as_array("MotionArrays.t", self.t, 3, (3,))
        B, K, _ = t.shape
        checks = {"r6": (self.r6, 3, (ROT6D_DIM,)), "pose": (self.pose, 3, None),
                  "joints": (self.joints, 4, (NUM_JOINTS, 3))}
        if self.vertices is not None:
            checks["vertices"] = (self.vertices, 4, (None, 3))
        for name, (value, nd, tail) in checks.items():
            a = np.asarray(value)
            fits = a.ndim == nd and a.shape[:2] == (B, K) and (
                tail is None or all(w is None or w == g for w, g in zip(tail, a.shape[2:])))
            if not fits:
                want = ", ".join(["B", "K"] + (["P"] if tail is None else ["…" if w is None else str(w) for w in tail]))
                raise EvalInputError(f"MotionArrays.{name}: expected ({want}) with (B, K) = {(B, K)} of t, "
                                     f"got shape {a.shape}")
        if self.pose_space not in POSE_SPACES:
            raise EvalInputError(f"MotionArrays.pose_space: {self.pose_space!r} is not one of {POSE_SPACES}")

    def __len__(self) -> int:
        return int(np.shape(self.t)[0])

    @property
    def horizon(self) -> int:
        return int(np.shape(self.t)[1])


@dataclass(frozen=True)
class StartBodies:
    """The observed body at frame T that every motion of the batch starts from."""

    t0: np.ndarray                       # (B, 3) world pelvis at T
    r0: np.ndarray                       # (B, 6) root orientation at T
    joints0: Optional[np.ndarray] = None  # (B, 55, 3) joints at T: the joint step includes the step into frame 1


@dataclass(frozen=True)
class BatchMetrics:
    """Per-sample values of one batch (what :class:`EvalAccumulator` collects)."""

    transl_l1: np.ndarray                # (B,) m
    orient_l1: np.ndarray                # (B,)
    pose_l1: np.ndarray                  # (B,)
    mpjpe_mm: np.ndarray                 # (B,) global
    mpjpe_root_mm: np.ndarray            # (B,) root-relative
    mpvpe_mm: Optional[np.ndarray]       # (B,) global; None without vertices
    contact: Optional[np.ndarray]        # (B,) share of bodies; None without scene or vertices
    non_collision: Optional[np.ndarray]  # (B,) share of vertices, mean over bodies
    skating: np.ndarray                  # (N,) m/frame, every foot-contact frame pair
    joint_step: np.ndarray               # (B,) m/frame
    motion_features_gt: np.ndarray       # (B, D) route + pose window features
    motion_features_pred: np.ndarray
    kinetic_features_gt: np.ndarray      # (B, 3 J)
    kinetic_features_pred: np.ndarray
    pose_space: str
    bodies: int                          # B K


@dataclass(frozen=True)
class DiversityResult:
    """Sampling diversity (mean pairwise distance of S samples per condition, averaged over conditions)."""

    goal_apd_m: Optional[float] = None      # GoalNet: goal positions t̂_G, m
    route_apd_m: Optional[float] = None     # RouteNet/PoseNet samples: pelvis routes, m
    pose_apd_mm: Optional[float] = None     # PoseNet: joints (global), mm
    latent_apd: Optional[float] = None      # PoseNet: θp, latent units
    samples_per_condition: int = 0
    conditions: int = 0


@dataclass(frozen=True)
class EvalResult:
    """All metrics of one method over an evaluation set (units in the field comments)."""

    samples: int                         # evaluated motions (conditions)
    bodies: int                          # evaluated bodies (samples x K frames)
    transl_l1_m: float                   # mean |t̂ - t| per axis and frame, m
    orient_l1: float                     # mean |r̂ - r| per 6-D component and frame
    pose_l1: float                       # mean |θ̂ - θ| per component and frame (pose_space)
    pose_space: str                      # "latent" (θp, the paper's) or "axis-angle" (rad)
    mpjpe_mm: float                      # global MPJPE, mm (the paper's convention)
    mpjpe_root_mm: float                 # root-relative MPJPE, mm
    mpvpe_mm: Optional[float]            # global MPVPE, mm
    contact: Optional[float]             # share of bodies in contact (PSI), [0, 1]
    non_collision: Optional[float]       # mean share of vertices in free space (PSI), [0, 1]
    fd_motion: Optional[float]           # FD of standardised route + pose windows
    fd_kinetic: Optional[float]          # FD of standardised kinetic features
    skating_p50_m: float                 # foot skating, m/frame (NaN: no foot contact)
    skating_p95_m: float
    skating_pairs: int                   # foot-contact frame pairs measured
    joint_step_max_m: float              # largest frame-to-frame joint displacement, m/frame
    joint_step_mean_m: float             # mean over samples of each sample's largest step
    diversity: Optional[DiversityResult] = None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


# ------------------------------------------------------------------------- bodies
def motion_bodies(model: BodyModel, t, r6, betas, body_pose, hand_pca, chunk: int = 480,
                  vertices: bool = True, prior: Optional[PosePrior] = None) -> dict[str, np.ndarray]:
    """World ``joints (B, K, 55, 3)`` and ``vertices (B, K, V, 3)`` of B motions of K frames.

    ``t (B, K, 3)``, ``r6 (B, K, 6)``, ``betas (B, 10)`` (one shape per motion),
    ``body_pose (B, K, 21, 3)`` axis-angle or ``(B, K, 32)`` θp (decoded with
    ``prior``, or the model's), ``hand_pca (B, K, 2, 12)``; ``chunk`` bodies
    per body-model pass.
    """
    t = np.asarray(t, np.float32)
    B, K, _ = t.shape
    flat = lambda a: np.asarray(a, np.float32).reshape(B * K, *np.shape(a)[2:])  # noqa: E731 (B K, ...)
    bt, br, bp, bh = flat(t), flat(r6), flat(body_pose), flat(hand_pca)
    bb = np.repeat(np.asarray(betas, np.float32), K, axis=0)                       # (B K, 10)
    J, V = [], []
    with torch.no_grad():
        for a in range(0, B * K, chunk):
            s = slice(a, a + chunk)
            out = model.forward(BodyParams(t=bt[s], r=br[s], betas=bb[s], body_pose=bp[s], hand_pose=bh[s]),
                                prior=prior)
            J.append(out.joints.numpy())
            if vertices:
                V.append(out.vertices.numpy())
    res = {"joints": np.concatenate(J).reshape(B, K, NUM_JOINTS, 3)}
    if vertices:
        res["vertices"] = np.concatenate(V).reshape(B, K, -1, 3)
    return res


# ------------------------------------------------------------------------- one batch
def _sdf_of(scene_distance: SceneDistance, points: np.ndarray) -> np.ndarray:
    """Signed distance (B, ...) at points (B, ..., 3): one callable for all, or one per sample."""
    if callable(scene_distance):
        return np.stack([physical.scene_sdf_at(scene_distance, p) for p in points])
    if len(scene_distance) != len(points):
        raise EvalInputError(f"scene_distance: {len(scene_distance)} callables for {len(points)} samples")
    return np.stack([physical.scene_sdf_at(f, p) for f, p in zip(scene_distance, points)])


def evaluate_batch(gt: MotionArrays, pred: MotionArrays, start: StartBodies, cfg: EvalConfig = EvalConfig(),
                   scene_distance: Optional[SceneDistance] = None, fps: float = FPS) -> BatchMetrics:
    """Per-sample metrics of predictions ``pred`` against ground truth ``gt`` (same B, K)."""
    if (len(gt), gt.horizon) != (len(pred), pred.horizon):
        raise EvalInputError(f"evaluate_batch: ground truth has (B, K) = {(len(gt), gt.horizon)}, "
                             f"prediction {(len(pred), pred.horizon)}")
    if gt.pose_space != pred.pose_space:
        raise EvalInputError(f"evaluate_batch: pose spaces differ (ground truth {gt.pose_space!r}, "
                             f"prediction {pred.pose_space!r}); compare like with like")
    B, K = len(gt), gt.horizon
    with_vertices = gt.vertices is not None and pred.vertices is not None
    mpvpe = contact = non_col = None
    if with_vertices:
        mpvpe = reconstruction.mpvpe(pred.vertices, gt.vertices)
        if scene_distance is not None:
            sdf = _sdf_of(scene_distance, pred.vertices)                              # (B, K, V)
            contact = physical.contact(sdf, cfg.contact_tolerance)
            non_col = physical.non_collision(sdf)
    feet = np.asarray(pred.joints)[:, :, list(physical.FOOT_JOINTS)]                 # (B, K, 2, 3)
    if scene_distance is not None:
        height = _sdf_of(scene_distance, feet)                                        # (B, K, 2)
    else:
        height = feet[..., 2] - cfg.floor_height
    steps_of = np.asarray(pred.joints)
    if start.joints0 is not None:
        j0 = as_array("StartBodies.joints0", start.joints0, 3, (NUM_JOINTS, 3))
        steps_of = np.concatenate([j0[:, None], steps_of], axis=1)                    # (B, 1 + K, 55, 3)
    fm = lambda m: frechet.motion_features(m.t, m.r6, m.pose, start.t0, start.r0, cfg.fd_frame_stride)  # noqa: E731
    kin = lambda m: frechet.kinetic_features(np.asarray(m.joints)[:, :, KINETIC_JOINTS], fps)          # noqa: E731
    return BatchMetrics(
        transl_l1=reconstruction.transl_l1(pred.t, gt.t),
        orient_l1=reconstruction.orient_l1(pred.r6, gt.r6),
        pose_l1=reconstruction.pose_l1(pred.pose, gt.pose),
        mpjpe_mm=reconstruction.mpjpe(pred.joints, gt.joints),
        mpjpe_root_mm=reconstruction.mpjpe(pred.joints, gt.joints, root_relative=True),
        mpvpe_mm=mpvpe, contact=contact, non_collision=non_col,
        skating=physical.foot_skating(feet, height, cfg.foot_contact_height),
        joint_step=physical.joint_step(steps_of),
        motion_features_gt=fm(gt), motion_features_pred=fm(pred),
        kinetic_features_gt=kin(gt), kinetic_features_pred=kin(pred),
        pose_space=pred.pose_space, bodies=B * K,
    )


# ------------------------------------------------------------------------- accumulate
@dataclass
class EvalAccumulator:
    """Collects :class:`BatchMetrics` of one method and reduces them to an :class:`EvalResult`."""

    cfg: EvalConfig = field(default_factory=EvalConfig)
    batches: list[BatchMetrics] = field(default_factory=list)

    def add(self, metrics: BatchMetrics) -> None:
        if self.batches and metrics.pose_space != self.batches[0].pose_space:
            raise EvalInputError(f"EvalAccumulator: batch in pose space {metrics.pose_space!r} after "
                                 f"{self.batches[0].pose_space!r}")
        self.batches.append(metrics)

    def _cat(self, name: str) -> Optional[np.ndarray]:
        parts = [getattr(b, name) for b in self.batches]
        if any(p is None for p in parts):
            return None
        return np.concatenate(parts)

    def result(self, diversity_result: Optional[DiversityResult] = None) -> EvalResult:
        if not self.batches:
            raise EvalInputError("EvalAccumulator.result: no batch was added")
        c = self._cat
        mean = lambda a: None if a is None else float(a.mean())  # noqa: E731
        n = len(c("transl_l1"))
        fd_m = fd_k = None
        if n >= 2:
            fd_m = frechet.frechet_distance_sets(c("motion_features_gt"), c("motion_features_pred"), self.cfg.fd_min_std)
            fd_k = frechet.frechet_distance_sets(c("kinetic_features_gt"), c("kinetic_features_pred"), self.cfg.fd_min_std)
        p50, p95 = physical.skating_percentiles(c("skating"))
        step = c("joint_step")
        return EvalResult(
            samples=n, bodies=sum(b.bodies for b in self.batches),
            transl_l1_m=mean(c("transl_l1")), orient_l1=mean(c("orient_l1")), pose_l1=mean(c("pose_l1")),
            pose_space=self.batches[0].pose_space,
            mpjpe_mm=mean(c("mpjpe_mm")), mpjpe_root_mm=mean(c("mpjpe_root_mm")), mpvpe_mm=mean(c("mpvpe_mm")),
            contact=mean(c("contact")), non_collision=mean(c("non_collision")),
            fd_motion=fd_m, fd_kinetic=fd_k,
            skating_p50_m=p50, skating_p95_m=p95, skating_pairs=int(len(c("skating"))),
            joint_step_max_m=float(step.max()), joint_step_mean_m=float(step.mean()),
            diversity=diversity_result,
        )


def evaluate(gt: MotionArrays, pred: MotionArrays, start: StartBodies, cfg: EvalConfig = EvalConfig(),
             scene_distance: Optional[SceneDistance] = None, fps: float = FPS) -> EvalResult:
    """Every metric of one in-memory batch (see :func:`evaluate_batch` for larger sets)."""
    acc = EvalAccumulator(cfg)
    acc.add(evaluate_batch(gt, pred, start, cfg, scene_distance, fps))
    return acc.result()


def evaluate_diversity(goal_samples=None, route_samples=None, joint_samples=None,
                       latent_samples=None) -> DiversityResult:
    """Sampling diversity from S samples per condition of whichever outputs are given:
    goals ``(B, S, 3)``, routes ``(B, S, K, 3)``, joints ``(B, S, K, J, 3)``, θp ``(B, S, K, 32)``."""
    given = [x for x in (goal_samples, route_samples, joint_samples, latent_samples) if x is not None]
    if not given:
        raise EvalInputError("evaluate_diversity: give at least one set of samples")
    shapes = {np.shape(x)[:2] for x in given}
    if len(shapes) > 1:
        raise EvalInputError(f"evaluate_diversity: the sample sets disagree on (B, S): {sorted(shapes)}")
    B, S = shapes.pop()
    apd = lambda x, scale=1.0: None if x is None else float(diversity.mean_pairwise_distance(x).mean() * scale)  # noqa: E731
    return DiversityResult(goal_apd_m=apd(goal_samples), route_apd_m=apd(route_samples),
                           pose_apd_mm=apd(joint_samples, reconstruction.M_TO_MM), latent_apd=apd(latent_samples),
                           samples_per_condition=int(S), conditions=int(B))


# ------------------------------------------------------------------------- table
#: Columns of the paper's Tables 1, 2 and 5 (name, header with unit, value of an EvalResult), then ours.
def _pct(x):
    return None if x is None else 100.0 * x


PAPER_COLUMNS = (
    ("Transl. (cm)", lambda r: 100.0 * r.transl_l1_m),
    ("Orient. (×100)", lambda r: 100.0 * r.orient_l1),
    ("Pose (×100)", lambda r: 100.0 * r.pose_l1),
    ("MPJPE (mm)", lambda r: r.mpjpe_mm),
    ("MPVPE (mm)", lambda r: r.mpvpe_mm),
    ("Cont. (%)", lambda r: _pct(r.contact)),
    ("Non-col. (%)", lambda r: _pct(r.non_collision)),
)
EXTRA_COLUMNS = (
    ("FD", lambda r: r.fd_motion),
    ("FD kin.", lambda r: r.fd_kinetic),
    ("Skate p50 / p95 (cm/frame)", lambda r: (100.0 * r.skating_p50_m, 100.0 * r.skating_p95_m)),
    ("Max joint step (cm/frame)", lambda r: 100.0 * r.joint_step_max_m),
)
DIVERSITY_COLUMNS = (
    ("APD goal (m)", lambda d: d.goal_apd_m),
    ("APD pose (mm)", lambda d: d.pose_apd_mm),
)


def _cell(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, tuple):
        return " / ".join(_cell(x) for x in v)
    if isinstance(v, float) and math.isnan(v):
        return "–"
    return f"{v:.2f}"


def format_table(rows: Sequence[tuple[str, EvalResult]], extra: bool = True) -> str:
    """Markdown table of named results: the paper's columns (Methods | Transl. | Orient. |
    Pose | MPJPE | MPVPE | Cont. | Non-col.), then FD, foot skating and the joint step
    (``extra``), and sampling diversity when any row has it.  A Pose value marked ``*``
    is an axis-angle L1 (rad) instead of the latent θp L1."""
    cols = list(PAPER_COLUMNS) + (list(EXTRA_COLUMNS) if extra else [])
    div = [c for c in DIVERSITY_COLUMNS if any(r.diversity is not None and c[1](r.diversity) is not None
                                              for _, r in rows)]
    head = ["Methods"] + [c[0] for c in cols] + [c[0] for c in div]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    marked = False
    for name, r in rows:
        cells = []
        for title, get in cols:
            s = _cell(get(r))
            if title.startswith("Pose") and r.pose_space != "latent" and s != "–":
                s, marked = s + "*", True
            cells.append(s)
        cells += [_cell(get(r.diversity) if r.diversity is not None else None) for _, get in div]
        lines.append("| " + " | ".join([name] + cells) + " |")
    if marked:
        lines.append("")
        lines.append("\\* Pose: L1 of the 21 × 3 axis-angle body pose (rad, ×100); the dataset has no θp latents.")
    return "\n".join(lines)
