"""Signed distance grids in the layout PROX uses, and their construction.

On disk (PROX ``sdf/`` folder, also read by POSA and the DEMOS baselines):

* ``<scene>_sdf.npy`` - float32, ``dim**3`` values (stored here as a
  (dim, dim, dim) array; PROX code reshapes whatever it loads to that shape).
  C order, **first index along x, second y, third z**: ``sdf[i, j, k]`` is the
  distance at ``min + (i, j, k) * (max - min) / (dim - 1)``.  PROX queries it
  with ``F.grid_sample(sdf.view(1, 1, dim, dim, dim), norm[..., [2, 1, 0]])``
  where ``norm = (p - min) / (max - min) * 2 - 1``: grid_sample's (x, y, z)
  index (W, H, D), so the reversed coordinates put x on D (the first axis).
  Nodes are corner-aligned (``align_corners=True``): node 0 at ``min``,
  node dim-1 at ``max``; points outside are clamped to the border.
* ``<scene>.json`` - ``{"min": [x, y, z], "max": [x, y, z], "dim": int}``
  (POSA's files add ``"badding_val"`` and ``"bbox"``; extra keys are ignored).

Sign convention: negative inside objects, positive in free space, metres.

Construction from a scene: one closed mesh per primitive; primitives are
grouped so that no two in a group overlap (their AABBs are apart), because
open3d's RaycastingScene decides the sign by ray parity, which is wrong where
closed meshes overlap.  The unsigned distance to all triangles is exact
outside every solid; inside points take the minimum over groups of the
group's signed distance (the usual union SDF: minus the deepest containing
primitive's depth).
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from demos_ros.core.world.config import SDFConfig
from demos_ros.core.world.geometry import primitive_aabb
from demos_ros.core.world.mesh import primitive_mesh
from demos_ros.core.world.scene import Primitive, Scene

log = logging.getLogger(__name__)


class SDFFormatError(ValueError):
    """An SDF file pair is missing, inconsistent or malformed; the message names the file."""


@dataclass(frozen=True)
class SDFGrid:
    """A cubic signed-distance grid (PROX layout): ``values[i, j, k]`` at
    ``grid_min + (i, j, k) * spacing`` with ``spacing = (max - min) / (dim - 1)``."""

    values: np.ndarray        # (dim, dim, dim) float32
    grid_min: np.ndarray      # (3,) float64
    grid_max: np.ndarray      # (3,) float64

    def __post_init__(self) -> None:
        v = np.ascontiguousarray(self.values, dtype=np.float32)
        if v.ndim != 3 or len(set(v.shape)) != 1 or v.shape[0] < 2:
            raise SDFFormatError(f"SDF values must be a cubic (dim, dim, dim) grid with dim >= 2, got {v.shape}")
        lo = np.asarray(self.grid_min, dtype=np.float64).reshape(3)
        hi = np.asarray(self.grid_max, dtype=np.float64).reshape(3)
        if not np.all(hi > lo):
            raise SDFFormatError(f"SDF max {hi} must exceed min {lo} on every axis")
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "grid_min", lo)
        object.__setattr__(self, "grid_max", hi)

    @property
    def dim(self) -> int:
        return int(self.values.shape[0])

    @property
    def spacing(self) -> np.ndarray:
        """(3,) distance between neighbouring nodes per axis."""
        return (self.grid_max - self.grid_min) / (self.dim - 1)

    def node_points(self) -> np.ndarray:
        """World coordinates (dim, dim, dim, 3) of every node."""
        return grid_nodes(self.grid_min, self.grid_max, self.dim)

    # ----------------------------------------------------------------- files
    @classmethod
    def from_files(cls, npy_path: str | Path, json_path: str | Path) -> "SDFGrid":
        """Load a PROX-layout pair ``<scene>_sdf.npy`` + ``<scene>.json``."""
        npy_path, json_path = Path(npy_path), Path(json_path)
        for p in (npy_path, json_path):
            if not p.is_file():
                raise SDFFormatError(f"SDF file {p} does not exist")
        try:
            meta = json.loads(json_path.read_text())
        except json.JSONDecodeError as exc:
            raise SDFFormatError(f"{json_path}: not valid JSON: {exc}") from exc
        for key in ("min", "max", "dim"):
            if key not in meta:
                raise SDFFormatError(f"{json_path}: missing key '{key}' (need 'min', 'max', 'dim')")
        dim = meta["dim"]
        if isinstance(dim, bool) or not isinstance(dim, int):
            raise SDFFormatError(f"{json_path}: 'dim' must be an integer, got {dim!r}")
        raw = np.load(npy_path, allow_pickle=False)
        if raw.size != dim ** 3:
            raise SDFFormatError(f"{npy_path}: holds {raw.size} values but {json_path} says dim={dim} "
                                 f"({dim ** 3} values)")
        return cls(raw.reshape(dim, dim, dim).astype(np.float32), np.asarray(meta["min"], dtype=np.float64),
                   np.asarray(meta["max"], dtype=np.float64))

    @classmethod
    def from_dir(cls, directory: str | Path, name: str) -> "SDFGrid":
        d = Path(directory)
        return cls.from_files(d / f"{name}_sdf.npy", d / f"{name}.json")

    def save(self, directory: str | Path, name: str) -> tuple[Path, Path]:
        """Write ``<name>_sdf.npy`` and ``<name>.json``; returns both paths."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        npy, js = d / f"{name}_sdf.npy", d / f"{name}.json"
        np.save(npy, self.values)
        js.write_text(json.dumps({"min": [float(v) for v in self.grid_min],
                                  "max": [float(v) for v in self.grid_max], "dim": self.dim}))
        return npy, js

    # ----------------------------------------------------------------- query
    def distance(self, points: np.ndarray, return_gradient: bool = False):
        """Trilinear signed distance (N,) at points (N, 3); with
        ``return_gradient`` also d(distance)/d(point) (N, 3).  Points outside
        the grid are clamped to its border (PROX's ``padding_mode='border'``;
        the gradient is zero along clamped axes)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        N = len(p)
        D = self.dim
        u = (p - self.grid_min) / self.spacing                       # (N, 3) node units
        inside_axis = (u >= 0.0) & (u <= D - 1)
        u = np.clip(u, 0.0, D - 1)
        i0 = np.minimum(np.floor(u).astype(np.int64), D - 2)         # (N, 3)
        f = u - i0                                                   # (N, 3) in [0, 1]
        flat = self.values.reshape(-1)
        base = (i0[:, 0] * D + i0[:, 1]) * D + i0[:, 2]              # (N,)
        c = np.empty((N, 2, 2, 2), dtype=np.float64)                 # corner values c[dx, dy, dz]
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    c[:, dx, dy, dz] = flat[base + (dx * D + dy) * D + dz]
        fx, fy, fz = f[:, 0, None, None], f[:, 1, None], f[:, 2]
        cx = c[:, 0] * (1 - fx) + c[:, 1] * fx                       # (N, 2, 2) over (dy, dz)
        cxy = cx[:, 0] * (1 - fy) + cx[:, 1] * fy                    # (N, 2) over dz
        d = cxy[:, 0] * (1 - fz) + cxy[:, 1] * fz
        if not return_gradient:
            return d
        gz = cxy[:, 1] - cxy[:, 0]
        gy_ = (cx[:, 1] - cx[:, 0])                                  # (N, 2) over dz
        gy = gy_[:, 0] * (1 - fz) + gy_[:, 1] * fz
        dxc = c[:, 1] - c[:, 0]                                      # (N, 2, 2)
        dxy = dxc[:, 0] * (1 - fy) + dxc[:, 1] * fy
        gx = dxy[:, 0] * (1 - fz) + dxy[:, 1] * fz
        g = np.stack([gx, gy, gz], axis=1) / self.spacing * inside_axis
        return d, g

    __call__ = distance


def grid_nodes(grid_min, grid_max, dim: int) -> np.ndarray:
    """Node coordinates (dim, dim, dim, 3), first index x (PROX order)."""
    axes = [np.linspace(grid_min[a], grid_max[a], dim) for a in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    return np.stack([X, Y, Z], axis=-1)


def disjoint_groups(prims: list[Primitive], pad: float = 1e-3) -> list[list[int]]:
    """Greedy colouring: primitive indices split into groups whose AABBs do not touch."""
    boxes = [primitive_aabb(p) for p in prims]
    lo = np.array([b[0] for b in boxes]) - pad
    hi = np.array([b[1] for b in boxes]) + pad
    groups: list[list[int]] = []
    for k in range(len(prims)):
        for g in groups:
            gi = np.asarray(g)
            overlap = np.all((lo[gi] <= hi[k]) & (hi[gi] >= lo[k]), axis=1)
            if not overlap.any():
                g.append(k)
                break
        else:
            groups.append([k])
    return groups


def _raycasting_scene(meshes):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    for v, f in meshes:
        scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    return scene


def signed_distance_primitives(prims: list[Primitive], points: np.ndarray, nthreads: int = 1,
                               nsamples: int = 3) -> np.ndarray:
    """Signed distance (N,) of points (N, 3) to the union of closed primitive meshes."""
    import open3d as o3d

    q = o3d.core.Tensor(np.ascontiguousarray(points, dtype=np.float32))
    meshes = [primitive_mesh(p) for p in prims]
    dist = _raycasting_scene(meshes).compute_distance(q, nthreads=nthreads).numpy().astype(np.float32)
    groups = disjoint_groups(prims)
    xyz = [np.ascontiguousarray(points[:, a], dtype=np.float32) for a in range(3)]
    inside = np.zeros(len(points), dtype=bool)
    scenes = []
    for g in groups:
        # Only points inside one of the group's bounding boxes can be inside the group.
        cand = np.zeros(len(points), dtype=bool)
        for k in g:
            lo, hi = primitive_aabb(prims[k])
            m = (xyz[0] >= lo[0]) & (xyz[0] <= hi[0])
            m &= (xyz[1] >= lo[1]) & (xyz[1] <= hi[1])
            m &= (xyz[2] >= lo[2]) & (xyz[2] <= hi[2])
            cand |= m
        idx = np.flatnonzero(cand)
        if idx.size == 0:
            continue
        s = _raycasting_scene([meshes[k] for k in g])
        occ = s.compute_occupancy(o3d.core.Tensor(np.ascontiguousarray(points[idx], dtype=np.float32)),
                                  nthreads=nthreads, nsamples=nsamples).numpy().astype(bool)
        inside[idx[occ]] = True
        scenes.append(s)
    if inside.any():
        qi = o3d.core.Tensor(np.ascontiguousarray(points[inside], dtype=np.float32))
        best = np.full(int(inside.sum()), np.inf, dtype=np.float32)
        for s in scenes:
            np.minimum(best, s.compute_signed_distance(qi, nthreads=nthreads, nsamples=nsamples).numpy(), out=best)
        dist[inside] = best
    log.debug("signed distance: %d primitives in %d disjoint groups, %d/%d points inside",
              len(prims), len(groups), int(inside.sum()), len(points))
    return dist


def scene_grid_bounds(scene: Scene, cfg: SDFConfig = SDFConfig()) -> tuple[np.ndarray, np.ndarray]:
    x0, y0, x1, y1 = scene.bounds
    m = cfg.margin
    lo = np.array([x0 - m, y0 - m, -m])
    hi = np.array([x1 + m, y1 + m, min(scene.height, cfg.max_height) + m])
    return lo, hi


def build_sdf(scene: Scene, cfg: SDFConfig = SDFConfig(), nthreads: int = 1) -> SDFGrid:
    """Signed distance grid of ``scene`` over its bounds (+ margin), PROX layout."""
    lo, hi = scene_grid_bounds(scene, cfg)
    nodes = grid_nodes(lo, hi, cfg.dim).reshape(-1, 3)                # (dim^3, 3)
    d = signed_distance_primitives(scene.primitives(), nodes, nthreads=nthreads)
    return SDFGrid(d.reshape(cfg.dim, cfg.dim, cfg.dim), lo, hi)
