"""Automatic anchor-based state annotation and locomotion phase (paper section 3.1).

Input: a body vertex sequence ``(T, V, 3)`` (world frame, REP-103: metres,
z up) sampled at ``fps``, a scene distance function and the vertex ids of
the anchor parts.  Output: per frame the anchored parts, the state
(:class:`~demos_ros.core.states.anchor_state.AnchorState`), the locomotion
phase ``p in [0, 1)`` and the phase step ``omega`` that PoseNet predicts
(``L_phase = sum_i |omega_i - omega_hat_i|``).

Anchors
-------
A part (``left_foot``, ``right_foot``, ``gluteus``, ``back``) is *anchored*
at frame t when

1. **contact**: at least ``contact_fraction`` of its vertices are closer
   than ``contact_distance`` to the scene (a fraction rather than "any
   vertex", so one stray vertex does not make contact and a rolling foot
   whose heel alone touches still does), and
2. **still**: its speed -- the mean over its vertices of the central-
   difference vertex speed at ``fps`` (one-sided at the ends; or, with
   ``speed_estimate: min_one_sided``, the smaller of the backward and forward
   speeds), smoothed by a centred running median of
   ``speed_smoothing_frames`` -- is below ``contact_speed``.

The per-part anchor flags are then cleaned in time: drop-outs of at most
``anchor_gap_frames`` inside an anchor are filled, and anchors shorter than
``min_anchor_frames`` are removed (except where they touch the ends of the
sequence, which may cut a real anchor short).

States and precedence
---------------------
Rules are applied in this order (a later rule overrides an earlier one):

* exactly one foot anchored -> LOCOMOTION; both feet -> IDLE;
* gluteus anchored -> SITTING, whatever the feet do (seated people keep
  their feet on the floor);
* back anchored -> LYING, whatever else is anchored (a lying body usually
  also rests its gluteus) -- provided the trunk is not upright: with
  ``lying_max_back_rise`` set (default 0.25 m) a back whose centroid is
  more than that above the gluteus' centroid is a seated body leaning on a
  backrest (or a standing one leaning on a wall) and the rules above apply.
  ``lying_max_back_rise: null`` gives the paper's literal rule (any
  anchored back is lying);
* nothing anchored -> INVALID (excluded from training).

Then short interruptions of walking are absorbed: a run of IDLE or INVALID
frames of at most ``locomotion_gap_frames`` between two LOCOMOTION runs
becomes LOCOMOTION.  This removes the double-support phases of gait (both
feet down for ~10 % of the cycle at each step) and brief flight or
threshold flicker; a genuine stop lasts longer.

Phase
-----
Within each LOCOMOTION run, the stance starts (the frames where a foot
becomes anchored) are the gait events: the phase is 0 at each left-stance
start and 0.5 at each right-stance start, and is linearly interpolated in
between, so it advances one cycle per stride (left strike to left strike).
Internally an unwrapped phase ``u`` grows by 0.5 between alternating events
and by 1.0 between two consecutive events of the same foot (a missed step of
the other foot); ``phase = u mod 1`` and ``omega_t = u_t - u_{t-1}``.

Partial strides at the ends of a run are extrapolated with the rate of the
nearest full half-stride (before the first event with the first interval's
rate, after the last event with the last interval's rate), so the phase is
continuous over the whole run.  With a single event the rate is
``0.5 / (default_step_time * fps)`` (one step of typical cadence); with no
event at all the run starts at 0.25 if the left foot is the anchored one
(mid left stance) or 0.75 otherwise and advances at that default rate.
A stance start at the very first frame of the sequence is not an event (the
stance began before the recording).  Phase and omega are 0 outside
locomotion; at the first frame of a run omega is the run's initial rate.

Timing: an event is the first frame a foot is *detected* anchored.  With
central differences that is about one frame after a foot that lands with
speed touches down (the difference still sees the last swing frame), so the
phase lags the physical strike by a near-constant 0.5-2 frames; omega is
unaffected.  ``speed_estimate: min_one_sided`` removes the extra frame.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Literal, Mapping, Optional, Sequence

import numpy as np

from demos_ros.core.states.anchor_state import AnchorState

#: Anchor parts, in the column order of :attr:`Annotation.anchored`.
ANCHOR_PARTS: tuple[str, ...] = ("left_foot", "right_foot", "gluteus", "back")
_LF, _RF, _GL, _BK = range(4)


class AnnotationError(ValueError):
    """Inputs to :func:`annotate` are inconsistent; the message says which."""


@dataclasses.dataclass(frozen=True)
class AnnotationConfig:
    """Thresholds of the anchor annotation (section ``annotation``, ``config/annotation.yaml``)."""

    # m. A vertex touches the scene when closer than this.  5 cm is the
    # contact threshold PROX/POSA-style works use for body-scene contact on
    # scanned scenes (scan noise and SMPL-X fitting error are a few cm).
    contact_distance: float = 0.05
    # Fraction of a part's vertices that must touch for the part to be in
    # contact.  10 %: a flat foot touches with its whole sole (~30 % of the
    # foot vertices), a heel strike or toe-off with a few; one noisy vertex
    # must not count.
    contact_fraction: float = 0.1
    # m/s. A part is still when its mean vertex speed is below this.  A
    # planted foot moves ~0 m/s, a swinging foot 2-4 m/s; 0.2 m/s (6.7 mm per
    # frame at 30 FPS) tolerates the frame-to-frame jitter of per-frame
    # fitted data such as PROX while rejecting sliding.
    contact_speed: float = 0.2
    # How the part speed is estimated: "central" differences, or
    # "min_one_sided" (min of backward and forward speed), which removes the
    # ~1 frame by which central differences delay the detected stance start
    # of a foot that lands with speed (see part_speed).
    speed_estimate: Literal["central", "min_one_sided"] = "central"
    # frames, odd. Centred running median of the part speed (3 = 0.1 s): it
    # suppresses single-frame jitter without delaying stance onsets.
    speed_smoothing_frames: int = 3
    # frames. Anchors shorter than this are dropped (3 = 0.1 s; a walking
    # stance lasts ~0.6 s).
    min_anchor_frames: int = 3
    # frames. Drop-outs inside an anchor up to this long are filled.
    anchor_gap_frames: int = 2
    # frames. IDLE/INVALID runs up to this long between locomotion become
    # locomotion: double support lasts ~10 % of a 1.0-1.6 s gait cycle,
    # i.e. up to ~5 frames at 30 FPS; 8 frames (0.27 s) leaves a margin.
    locomotion_gap_frames: int = 8
    # m, or null. An anchored back means LYING only if the back's centroid
    # rises less than this above the gluteus' centroid (trunk tilted more
    # than ~50 deg from vertical: upright trunk ~0.4 m, supine ~0).  Without
    # it (null, the paper's literal rule) a seated body leaning on a backrest
    # or a standing one leaning on a wall is annotated as lying.
    lying_max_back_rise: Optional[float] = 0.25
    # s. Duration of one step (half a stride) used for the phase rate where
    # a locomotion run has fewer than two gait events: 0.55 s is a cadence of
    # ~110 steps/min, mid-range of the typical 100-120.
    default_step_time: float = 0.55

    def __post_init__(self) -> None:
        if not self.contact_distance > 0:
            raise ValueError(f"annotation.contact_distance must be > 0 m, got {self.contact_distance}")
        if not 0 < self.contact_fraction <= 1:
            raise ValueError(f"annotation.contact_fraction must be in (0, 1], got {self.contact_fraction}")
        if self.speed_estimate not in ("central", "min_one_sided"):
            raise ValueError(
                f"annotation.speed_estimate must be 'central' or 'min_one_sided', got {self.speed_estimate!r}"
            )
        if not self.contact_speed > 0:
            raise ValueError(f"annotation.contact_speed must be > 0 m/s, got {self.contact_speed}")
        if self.speed_smoothing_frames < 1 or self.speed_smoothing_frames % 2 == 0:
            raise ValueError(
                f"annotation.speed_smoothing_frames must be an odd number >= 1, got {self.speed_smoothing_frames}"
            )
        for name in ("min_anchor_frames", "anchor_gap_frames", "locomotion_gap_frames"):
            if getattr(self, name) < 0:
                raise ValueError(f"annotation.{name} must be >= 0, got {getattr(self, name)}")
        if self.lying_max_back_rise is not None and not self.lying_max_back_rise > 0:
            raise ValueError(
                f"annotation.lying_max_back_rise must be > 0 m or null, got {self.lying_max_back_rise}"
            )
        if not self.default_step_time > 0:
            raise ValueError(f"annotation.default_step_time must be > 0 s, got {self.default_step_time}")

    @classmethod
    def from_config(cls, paths=None) -> "AnnotationConfig":
        from demos_ros.core.config import load_section

        return load_section(cls, "annotation", paths)


@dataclasses.dataclass(frozen=True, eq=False)
class Annotation:
    """Per-frame annotation of a sequence of T frames."""

    states: np.ndarray  # (T,) int8, AnchorState values
    phase: np.ndarray  # (T,) float32 in [0, 1); 0 outside locomotion
    omega: np.ndarray  # (T,) float32 phase step per frame; 0 outside locomotion
    anchored: np.ndarray  # (T, P) bool, columns in part_names order (after temporal cleaning)
    part_names: tuple[str, ...]  # ANCHOR_PARTS
    contact_fraction: np.ndarray  # (T, P) float32 fraction of part vertices within contact_distance
    speed: np.ndarray  # (T, P) float32 smoothed mean vertex speed, m/s
    fps: float

    def part(self, name: str) -> np.ndarray:
        """(T,) anchor flags of one part."""
        return self.anchored[:, self.part_names.index(name)]

    @property
    def valid(self) -> np.ndarray:
        """(T,) frames usable for training (state != INVALID)."""
        return self.states != AnchorState.INVALID


# --------------------------------------------------------------------------
# run-length helpers (vectorised over runs)
# --------------------------------------------------------------------------
def _rle(x: np.ndarray):
    """x (T,) -> (starts, lengths, values) of its constant runs."""
    T = len(x)
    change = np.flatnonzero(x[1:] != x[:-1]) + 1
    starts = np.concatenate([[0], change])
    lengths = np.diff(np.concatenate([starts, [T]]))
    return starts, lengths, x[starts]


def clean_anchor(flags: np.ndarray, gap_frames: int, min_frames: int) -> np.ndarray:
    """(T,) bool -> (T,) bool: fill short interior gaps, then drop short interior anchors."""
    if len(flags) == 0:
        return flags.copy()
    _, lengths, values = _rle(flags)
    n = len(values)
    interior = np.zeros(n, bool)
    interior[1:-1] = True
    values = values.copy()
    values[interior & ~values & (lengths <= gap_frames)] = True
    x = np.repeat(values, lengths)
    _, lengths, values = _rle(x)
    n = len(values)
    interior = np.zeros(n, bool)
    interior[1:-1] = True
    values = values.copy()
    values[interior & values & (lengths < min_frames)] = False
    return np.repeat(values, lengths)


def classify_states(anchored: np.ndarray, back_upright: np.ndarray | None = None) -> np.ndarray:
    """(T, 4) anchor flags in ANCHOR_PARTS order -> (T,) int8 states (precedence in the module doc).

    ``back_upright`` (T,) bool, optional: frames whose trunk is upright; an
    anchored back makes those frames LYING only when it is not upright (a
    seated or standing body leaning on a backrest or a wall).
    """
    lf, rf, gl, bk = anchored[:, _LF], anchored[:, _RF], anchored[:, _GL], anchored[:, _BK]
    if back_upright is not None:
        bk = bk & ~back_upright
    s = np.full(len(anchored), AnchorState.INVALID, np.int8)
    s[lf ^ rf] = AnchorState.LOCOMOTION
    s[lf & rf] = AnchorState.IDLE
    s[gl] = AnchorState.SITTING
    s[bk] = AnchorState.LYING
    return s


def fill_locomotion_gaps(states: np.ndarray, gap_frames: int) -> np.ndarray:
    """Short IDLE/INVALID runs between two LOCOMOTION runs become LOCOMOTION."""
    if len(states) == 0 or gap_frames <= 0:
        return states.copy()
    _, lengths, values = _rle(states)
    loco = values == AnchorState.LOCOMOTION
    prev_loco = np.concatenate([[False], loco[:-1]])
    next_loco = np.concatenate([loco[1:], [False]])
    fillable = (values == AnchorState.IDLE) | (values == AnchorState.INVALID)
    values = values.copy()
    values[fillable & prev_loco & next_loco & (lengths <= gap_frames)] = AnchorState.LOCOMOTION
    return np.repeat(values, lengths).astype(np.int8)


def _moving_median(x: np.ndarray, w: int) -> np.ndarray:
    """Centred running median along axis 0 of (T, P), window w (odd), edges replicated.

    A median rather than a mean: it removes single-frame spikes (fitting
    jitter) without delaying the frame at which a landing foot comes to rest.
    """
    T = x.shape[0]
    if w <= 1 or T <= 1:
        return x
    h = w // 2
    padded = np.concatenate([np.repeat(x[:1], h, 0), x, np.repeat(x[-1:], h, 0)], 0)  # (T+2h, P)
    windows = np.stack([padded[k:k + T] for k in range(w)], 0)  # (w, T, P)
    return np.median(windows, axis=0)


# --------------------------------------------------------------------------
# phase
# --------------------------------------------------------------------------
def locomotion_phase(
    states: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    fps: float,
    default_step_time: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(T,) states and foot anchors -> (phase (T,), omega (T,)) float32, rules in the module doc."""
    T = len(states)
    phase = np.zeros(T, np.float64)
    omega = np.zeros(T, np.float64)
    if T == 0:
        return phase.astype(np.float32), omega.astype(np.float32)
    default_rate = 0.5 / (default_step_time * fps)  # phase per frame
    # stance starts (rising edges); frame 0 is never an event
    rise_l = np.flatnonzero(left[1:] & ~left[:-1]) + 1
    rise_r = np.flatnonzero(right[1:] & ~right[:-1]) + 1
    ev_t_all = np.concatenate([rise_l, rise_r])
    ev_f_all = np.concatenate([np.zeros(len(rise_l), np.int8), np.ones(len(rise_r), np.int8)])
    order = np.argsort(ev_t_all, kind="stable")
    ev_t_all, ev_f_all = ev_t_all[order], ev_f_all[order]

    starts, lengths, values = _rle(states)
    for s, n in zip(starts[values == AnchorState.LOCOMOTION], lengths[values == AnchorState.LOCOMOTION]):
        e = s + n
        t = np.arange(s, e, dtype=np.float64)
        sel = (ev_t_all >= s) & (ev_t_all < e)
        ev_t = ev_t_all[sel].astype(np.float64)
        ev_f = ev_f_all[sel]
        if len(ev_t) == 0:
            u0 = 0.25 if left[s] and not right[s] else 0.75
            u = u0 + default_rate * (t - s)
        else:
            # a foot strike at the same frame as the other's: keep the order, +0.5 apart
            inc = np.where(ev_f[1:] != ev_f[:-1], 0.5, 1.0)
            ev_u = (0.0 if ev_f[0] == 0 else 0.5) + np.concatenate([[0.0], np.cumsum(inc)])
            # both feet striking on the same frame: keep the first event there
            # (np.interp needs increasing times); the phase still advances by
            # the dropped event's half cycle towards the next event
            keep = np.concatenate([[True], np.diff(ev_t) > 0])
            ev_t, ev_u = ev_t[keep], ev_u[keep]
            if len(ev_t) >= 2:
                rates = np.diff(ev_u) / np.diff(ev_t)
                r_first, r_last = rates[0], rates[-1]
            else:
                r_first = r_last = default_rate
            u = np.interp(t, ev_t, ev_u)
            before = t < ev_t[0]
            after = t > ev_t[-1]
            u[before] = ev_u[0] - r_first * (ev_t[0] - t[before])
            u[after] = ev_u[-1] + r_last * (t[after] - ev_t[-1])
        phase[s:e] = np.mod(u, 1.0)
        om = np.empty(n)
        om[1:] = np.diff(u)
        om[0] = om[1] if n > 1 else default_rate
        omega[s:e] = om
    p32 = phase.astype(np.float32)
    p32[p32 >= 1.0] = 0.0  # float32 rounding of values just below 1
    return p32, omega.astype(np.float32)


def part_speed(Xp: np.ndarray, offsets: np.ndarray, counts: np.ndarray, fps: float,
               estimate: str = "central") -> np.ndarray:
    """Mean vertex speed of each part, (T, Vp, 3) part vertices -> (T, P) m/s.

    ``"central"``: central differences ``(x[t+1] - x[t-1]) / 2`` (one-sided at
    the ends).  ``"min_one_sided"``: the smaller of the part's mean backward
    and mean forward speed, so a part is still on every frame it does not
    leave or arrive at -- the frame a foot lands on already counts as still.
    """
    T, Vp, _ = Xp.shape
    if T < 2:
        return np.zeros((T, len(counts)))
    if estimate == "central":
        vspeed = np.linalg.norm(np.gradient(Xp, axis=0), axis=-1) * fps  # (T, Vp)
        return np.add.reduceat(vspeed, offsets, axis=1) / counts  # (T, P)
    step = np.linalg.norm(np.diff(Xp, axis=0), axis=-1) * fps  # (T-1, Vp) between frames
    step = np.add.reduceat(step, offsets, axis=1) / counts  # (T-1, P)
    backward = np.concatenate([step[:1], step], axis=0)  # (T, P): frame t-1 -> t
    forward = np.concatenate([step, step[-1:]], axis=0)  # (T, P): frame t -> t+1
    return np.minimum(backward, forward)


# --------------------------------------------------------------------------
# main entry point
# --------------------------------------------------------------------------
def _part_ids(parts: Mapping[str, np.ndarray], V: int) -> list[np.ndarray]:
    ids = []
    for name in ANCHOR_PARTS:
        if name not in parts:
            raise AnnotationError(
                f"annotate: parts has no '{name}' (it has {sorted(parts)}); pass vertex ids for "
                f"{list(ANCHOR_PARTS)}, e.g. demos_ros.core.body.parts.part_vertex_ids(model)"
            )
        a = np.asarray(parts[name]).reshape(-1)
        if a.size == 0:
            raise AnnotationError(f"annotate: part '{name}' has no vertex ids")
        if not np.issubdtype(a.dtype, np.integer):
            raise AnnotationError(f"annotate: part '{name}' ids must be integers, got {a.dtype}")
        if a.min() < 0 or a.max() >= V:
            raise AnnotationError(
                f"annotate: part '{name}' has vertex ids outside [0, {V}) "
                f"(min {a.min()}, max {a.max()}); do the part ids belong to this mesh topology?"
            )
        ids.append(a.astype(np.int64))
    return ids


def annotate(
    vertices: np.ndarray,
    scene_distance: Callable[[np.ndarray], np.ndarray],
    parts: Mapping[str, Sequence[int] | np.ndarray],
    cfg: AnnotationConfig = AnnotationConfig(),
    fps: float = 30.0,
) -> Annotation:
    """Annotate anchors, states, phase and omega of a vertex sequence.

    ``vertices`` (T, V, 3) world coordinates (m, z up) at ``fps``;
    ``scene_distance`` maps (N, 3) points to (N,) distances to the scene
    (unsigned, or signed with negative inside -- penetration counts as
    contact); ``parts`` maps each of :data:`ANCHOR_PARTS` to vertex ids
    (other keys are ignored).  All frames are processed at once; the scene
    distance is called once with every part vertex of every frame.
    """
    X = np.asarray(vertices)
    if X.ndim != 3 or X.shape[2] != 3:
        raise AnnotationError(f"annotate: vertices must be (T, V, 3), got {X.shape}")
    if not fps > 0:
        raise AnnotationError(f"annotate: fps must be > 0, got {fps}")
    T, V, _ = X.shape
    ids = _part_ids(parts, V)
    counts = np.array([len(a) for a in ids])  # (P,)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])  # (P,)
    P = len(ids)
    if T == 0:
        z = np.zeros((0, P))
        return Annotation(np.zeros(0, np.int8), np.zeros(0, np.float32), np.zeros(0, np.float32),
                          z.astype(bool), ANCHOR_PARTS, z.astype(np.float32), z.astype(np.float32), float(fps))
    Xp = X[:, np.concatenate(ids)].astype(np.float64)  # (T, Vp, 3) part vertices
    if not np.isfinite(Xp).all():
        raise AnnotationError("annotate: part vertices contain NaN or inf")
    Vp = Xp.shape[1]

    d = np.asarray(scene_distance(Xp.reshape(T * Vp, 3)), dtype=np.float64)  # (T*Vp,)
    if d.shape != (T * Vp,):
        raise AnnotationError(
            f"annotate: scene_distance returned shape {d.shape} for {T * Vp} points; it must return (N,)"
        )
    near = (d.reshape(T, Vp) < cfg.contact_distance).astype(np.float64)  # (T, Vp)
    frac = np.add.reduceat(near, offsets, axis=1) / counts  # (T, P)

    speed = part_speed(Xp, offsets, counts, fps, cfg.speed_estimate)  # (T, P) m/s
    speed = _moving_median(speed, cfg.speed_smoothing_frames)

    raw = (frac >= cfg.contact_fraction) & (speed < cfg.contact_speed)  # (T, P)
    anchored = np.stack(
        [clean_anchor(raw[:, k], cfg.anchor_gap_frames, cfg.min_anchor_frames) for k in range(P)], axis=1
    )  # (T, P)
    back_upright = None
    if cfg.lying_max_back_rise is not None:
        # trunk direction proxy: height of the back's centroid over the gluteus' centroid
        z_mean = np.add.reduceat(Xp[..., 2], offsets, axis=1) / counts  # (T, P)
        back_upright = (z_mean[:, _BK] - z_mean[:, _GL]) > cfg.lying_max_back_rise  # (T,)
    states = fill_locomotion_gaps(classify_states(anchored, back_upright), cfg.locomotion_gap_frames)
    phase, omega = locomotion_phase(
        states, anchored[:, _LF], anchored[:, _RF], fps, cfg.default_step_time
    )
    return Annotation(
        states=states,
        phase=phase,
        omega=omega,
        anchored=anchored,
        part_names=ANCHOR_PARTS,
        contact_fraction=frac.astype(np.float32),
        speed=speed.astype(np.float32),
        fps=float(fps),
    )
