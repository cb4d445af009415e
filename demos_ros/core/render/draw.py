"""Pictures of a scene with a body moving in it (matplotlib, Agg backend).

One frame = a perspective view of the scene cloud (points coloured by height,
ceiling points dropped so the room can be seen into) with the posed SMPL-X
body drawn as its mesh vertices and skeleton, plus a top-down inset with the
whole pelvis path, the part already walked and the current heading, and a
caption with the frame number, anchor state and phase.

Pure drawing: the caller passes the scene points, the body's world vertices
and joints per frame (:func:`body_geometry` computes them with the body model)
and the pelvis path.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import torch

from demos_ros.core.body.model import BodyParams

STATE_NAMES = {-1: "invalid", 0: "idle", 1: "locomotion", 2: "sitting", 3: "lying"}
STATE_COLORS = {-1: "0.5", 0: "tab:blue", 1: "tab:green", 2: "tab:orange", 3: "tab:purple"}

#: Bones drawn for the skeleton: SMPL-X body joints (child, parent) of joints 1..21.
SKELETON_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)


@dataclass(frozen=True)
class View:
    """Camera and layout of a picture."""

    width: int = 960             # pixels
    height: int = 540
    dpi: int = 100
    elev: float = 32.0           # camera elevation, degrees
    azim: Optional[float] = None  # camera azimuth, degrees; None: behind-right of the mean heading
    radius: float = 2.2          # half-size (m) of the region shown around the body's path
    ceiling_cut: float = 2.0     # scene points higher than this above the floor are not drawn
    max_points: int = 30000      # scene points drawn (random subset beyond this)
    body_points: int = 3500      # mesh vertices drawn per frame (when no faces are given)
    follow_half: float = 3.0     # m: paths wider than this are shown by a view that follows the body


BODY_RGB = np.array([0.96, 0.62, 0.47])      # skin-like body colour
LIGHT = np.array([0.35, -0.45, 0.82]) / np.linalg.norm([0.35, -0.45, 0.82])   # light direction (world)


def shaded_mesh(vertices: np.ndarray, faces: np.ndarray, zorder: int = 3):
    """Poly3DCollection of a triangle mesh (V, 3), (F, 3) with Lambert shading from ``LIGHT``."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = vertices[faces]                                             # (F, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])        # (F, 3) face normals
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    shade = 0.35 + 0.65 * np.abs(n @ LIGHT)                           # (F,) two-sided Lambert
    pc = Poly3DCollection(tri, facecolors=BODY_RGB[None] * shade[:, None], edgecolors="none",
                          linewidths=0, zorder=zorder)
    return pc


def body_geometry(body_model, t: np.ndarray, r6: np.ndarray, betas: np.ndarray, body_pose: np.ndarray,
                  hand_pca: np.ndarray, chunk: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """World vertices (T, V, 3) and joints (T, 55, 3) of T frames (float32), in chunks of ``chunk``."""
    T = t.shape[0]
    verts, joints = [], []
    with torch.no_grad():
        for a in range(0, T, chunk):
            b = min(T, a + chunk)
            n = b - a
            out = body_model(BodyParams(t=t[a:b], r=r6[a:b], betas=np.broadcast_to(betas, (n, 10)),
                                        body_pose=body_pose[a:b], hand_pose=hand_pca[a:b]))
            verts.append(out.vertices.numpy().astype(np.float32))   # (n, V, 3)
            joints.append(out.joints.numpy().astype(np.float32))    # (n, 55, 3)
    return np.concatenate(verts), np.concatenate(joints)


def crop_scene(points: np.ndarray, path_xy: np.ndarray, radius: float, top: float, max_points: int,
               rng: np.random.Generator) -> np.ndarray:
    """Scene points (N', 3) within ``radius`` (box) around the path and below ``top``,
    a random subset of at most ``max_points``."""
    lo = path_xy.min(0) - radius
    hi = path_xy.max(0) + radius
    keep = ((points[:, 0] >= lo[0]) & (points[:, 0] <= hi[0]) & (points[:, 1] >= lo[1])
            & (points[:, 1] <= hi[1]) & (points[:, 2] <= top))
    pts = points[keep]
    if len(pts) > max_points:
        pts = pts[np.sort(rng.choice(len(pts), max_points, replace=False))]
    return pts


def default_azimuth(path_xy: np.ndarray, scene_xy: np.ndarray) -> float:
    """Camera azimuth (degrees): from the scene's middle towards the body's path, turned 35 deg,
    so the camera stands on the open side of the room and the far walls are the backdrop."""
    centre = 0.5 * (scene_xy.min(0) + scene_xy.max(0)) if len(scene_xy) else path_xy.mean(0)
    v = centre - path_xy.mean(0)
    if np.linalg.norm(v) < 0.5:                 # the body is in the middle: look along its path
        d = path_xy[-1] - path_xy[0]
        v = -d if np.linalg.norm(d) > 0.3 else np.array([1.0, -1.0])
    return float(np.degrees(np.arctan2(v[1], v[0])) + 35.0)


class FrameRenderer:
    """Draws frames of one scene + motion; the figure and the scene are built once."""

    def __init__(self, scene_points: np.ndarray, pelvis: np.ndarray, view: View = View(),
                 title: str = "", seed: int = 0, faces: Optional[np.ndarray] = None,
                 skeleton: bool = False) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        self.plt = plt
        self.view = view
        self.pelvis = np.asarray(pelvis, np.float64)                 # (T, 3)
        self.faces = None if faces is None else np.asarray(faces, np.int64)   # (F, 3) body mesh triangles
        self.skeleton = skeleton
        rng = np.random.default_rng(seed)
        floor_z = float(np.percentile(scene_points[:, 2], 2)) if len(scene_points) else 0.0
        self.floor_z = floor_z
        scene_points = np.asarray(scene_points, np.float32)
        top = floor_z + view.ceiling_cut
        self.points = crop_scene(scene_points, self.pelvis[:, :2], view.radius, top, view.max_points, rng)
        self.plan_points = crop_scene(scene_points, self.pelvis[:, :2], np.inf, top, view.max_points // 2, rng)
        self.fig = plt.figure(figsize=(view.width / view.dpi, view.height / view.dpi), dpi=view.dpi)
        self.ax = self.fig.add_axes((0.0, 0.0, 0.72, 0.93), projection="3d")
        self.ax.computed_zorder = False     # the body is drawn over the scene points
        self.inset = self.fig.add_axes((0.73, 0.33, 0.26, 0.6))
        self.title = title
        self._setup_3d()
        self._setup_inset()
        self._dynamic: list = []

    def _setup_3d(self) -> None:
        ax, v, pts = self.ax, self.view, self.points
        zmin, zmax = self.floor_z, self.floor_z + v.ceiling_cut
        ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=pts[:, 2], cmap="viridis", vmin=zmin, vmax=zmax,
                   s=2.4, linewidths=0, alpha=0.6, depthshade=False, zorder=1, axlim_clip=True)
        ax.plot(self.pelvis[:, 0], self.pelvis[:, 1], np.full(len(self.pelvis), self.floor_z + 0.01),
                color="crimson", lw=1.5, alpha=0.9, zorder=2, axlim_clip=True)
        lo = self.pelvis[:, :2].min(0) - v.radius * 0.75
        hi = self.pelvis[:, :2].max(0) + v.radius * 0.75
        c = (lo + hi) / 2
        half = float(max(hi - lo)) / 2
        #: a long path: the view follows the body (fixed size), else it shows the whole path
        self.follow = half > v.follow_half
        if self.follow:
            half = v.follow_half
        self.half = half
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_zlim(zmin, zmin + max(2.0, half))
        ax.set_box_aspect((1, 1, max(2.0, half) / half))
        azim = v.azim if v.azim is not None else default_azimuth(self.pelvis[:, :2], self.plan_points[:, :2])
        ax.view_init(elev=v.elev, azim=azim)
        ax.set_xlabel("x (m)", labelpad=-8)
        ax.set_ylabel("y (m)", labelpad=-8)
        ax.set_zlabel("z (m)", labelpad=-8)
        ax.tick_params(labelsize=7, pad=-3)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.pane.set_alpha(0.0)

    def _setup_inset(self) -> None:
        ax, pts = self.inset, self.plan_points
        order = np.argsort(pts[:, 2])                                 # higher points drawn last
        ax.scatter(pts[order, 0], pts[order, 1], c=pts[order, 2], cmap="viridis", s=1.0, linewidths=0,
                   vmin=self.floor_z, vmax=self.floor_z + self.view.ceiling_cut)
        ax.plot(self.pelvis[:, 0], self.pelvis[:, 1], color="crimson", lw=1.0, alpha=0.5)
        ax.set_aspect("equal")
        ax.set_title("top view: path", fontsize=8)
        ax.tick_params(labelsize=6)
        lo = pts[:, :2].min(0) if len(pts) else self.pelvis[:, :2].min(0)
        hi = pts[:, :2].max(0) if len(pts) else self.pelvis[:, :2].max(0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        import matplotlib as mpl

        cax = self.fig.add_axes((0.75, 0.255, 0.22, 0.018))
        norm = mpl.colors.Normalize(self.floor_z, self.floor_z + self.view.ceiling_cut)
        cb = self.fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap="viridis"), cax=cax, orientation="horizontal")
        cb.set_label("scene point height (m)", fontsize=7, labelpad=1)
        cb.ax.tick_params(labelsize=6)

    def draw(self, frame: int, vertices: np.ndarray, joints: np.ndarray, heading: float, state: int,
             phase: float, extra: str = "") -> np.ndarray:
        """Draw frame ``frame`` (its vertices (V, 3), joints (55, 3)); returns the RGB image (H, W, 3)."""
        for artist in self._dynamic:
            artist.remove()
        self._dynamic = []
        ax = self.ax
        color = STATE_COLORS.get(int(state), "k")
        if self.follow:
            c = self.pelvis[frame, :2]
            ax.set_xlim(c[0] - self.half, c[0] + self.half)
            ax.set_ylim(c[1] - self.half, c[1] + self.half)
        if self.faces is not None:
            self._dynamic.append(ax.add_collection3d(shaded_mesh(vertices, self.faces, zorder=3)))
        else:
            step = max(1, len(vertices) // self.view.body_points)
            vs = vertices[::step]
            self._dynamic.append(ax.scatter(vs[:, 0], vs[:, 1], vs[:, 2], color=BODY_RGB, s=2.0,
                                            linewidths=0, alpha=0.9, zorder=3))
        if self.skeleton or self.faces is None:
            for j, par in enumerate(SKELETON_PARENTS):
                if par < 0:
                    continue
                seg = joints[[par, j]]
                self._dynamic.extend(ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="darkred", lw=1.6, zorder=4))
        p = self.pelvis[frame]
        self._dynamic.extend(self.inset.plot(self.pelvis[:frame + 1, 0], self.pelvis[:frame + 1, 1],
                                             color="crimson", lw=1.8))
        self._dynamic.append(self.inset.scatter([p[0]], [p[1]], color=color, s=30, zorder=5,
                                                edgecolors="k", linewidths=0.5))
        self._dynamic.append(self.inset.arrow(p[0], p[1], 0.5 * np.cos(heading), 0.5 * np.sin(heading),
                                              width=0.04, color="k", zorder=6))
        name = STATE_NAMES.get(int(state), str(state))
        text = (f"{self.title}   frame {frame:4d}   t = {frame / 30.0:5.2f} s   state: {name}   "
                f"phase {phase:.2f}{('   ' + extra) if extra else ''}")
        self._dynamic.append(self.fig.text(0.01, 0.96, text, fontsize=9, color="k"))
        self._dynamic.append(self.fig.text(0.74, 0.17, _legend_text(), fontsize=7, va="top", family="monospace"))
        self.fig.canvas.draw()
        img = np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()   # (H, W, 3) uint8
        return img

    def close(self) -> None:
        self.plt.close(self.fig)


def _legend_text() -> str:
    return ("body: SMPL-X mesh (stand-in model)\n"
            "red line: pelvis path on the floor\n"
            "inset dot colour = anchor state\n"
            "  blue idle, green locomotion,\n"
            "  orange sitting, purple lying")


def frame_indices(T: int, every: int, limit: Optional[int]) -> Sequence[int]:
    """Frames to draw: every ``every``-th frame, at most ``limit`` of them (evenly spread)."""
    idx = np.arange(0, T, max(1, every))
    if limit is not None and len(idx) > limit:
        idx = idx[np.linspace(0, len(idx) - 1, limit).round().astype(int)]
    return [int(i) for i in idx]
