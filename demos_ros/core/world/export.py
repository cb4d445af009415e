"""Write a scene to disk in a PROX-like folder layout, and read it back.

    <root>/scenes/<scene_id>.json      scene description (Scene.save)
    <root>/scenes/<scene_id>.ply       triangle mesh (binary PLY, one closed mesh per primitive)
    <root>/sdf/<scene_id>_sdf.npy      signed distance grid (PROX layout, see sdf.py)
    <root>/sdf/<scene_id>.json         {"min", "max", "dim"}
    <root>/clouds/<scene_id>.npy       scan point cloud, float32 (N, 3)

PROX itself ships ``scenes/<name>.ply`` and ``sdf/<name>_sdf.npy`` +
``sdf/<name>.json``, so code written for PROX folders finds the same files.
"""
from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.mesh import scene_mesh
from demos_ros.core.world.scan import sample_scan
from demos_ros.core.world.scene import Scene
from demos_ros.core.world.sdf import SDFGrid, build_sdf


@dataclass(frozen=True)
class ExportedScene:
    scene: Scene
    sdf: SDFGrid
    cloud: np.ndarray                 # (N, 3) float32
    paths: dict


def scene_paths(root: str | Path, scene_id: str) -> dict:
    r = Path(root)
    return {"description": r / "scenes" / f"{scene_id}.json", "mesh": r / "scenes" / f"{scene_id}.ply",
            "sdf_npy": r / "sdf" / f"{scene_id}_sdf.npy", "sdf_json": r / "sdf" / f"{scene_id}.json",
            "cloud": r / "clouds" / f"{scene_id}.npy"}


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Binary little-endian PLY with float32 vertices and int32 triangle faces."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    face_rec = np.zeros(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face_rec["n"] = 3
    face_rec["v"] = faces
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(np.ascontiguousarray(vertices, dtype="<f4").tobytes())
        f.write(face_rec.tobytes())


def export_scene(scene: Scene, root: str | Path, cfg: WorldConfig = WorldConfig(), scan_seed: int = 0,
                 occlusion: bool | None = None) -> ExportedScene:
    """Write description, mesh, SDF and scan of ``scene`` under ``root``."""
    paths = scene_paths(root, scene.scene_id)
    for p in paths.values():
        p.parent.mkdir(parents=True, exist_ok=True)
    scene.save(paths["description"])
    mesh = scene_mesh(scene)
    write_ply(paths["mesh"], mesh.vertices, mesh.faces)
    sdf = build_sdf(scene, cfg.sdf)
    sdf.save(paths["sdf_npy"].parent, scene.scene_id)
    cloud = sample_scan(scene, cfg.scan, seed=scan_seed, occlusion=occlusion, mesh=mesh).points
    np.save(paths["cloud"], cloud)
    return ExportedScene(scene, sdf, cloud, paths)


def load_exported(root: str | Path, scene_id: str) -> ExportedScene:
    """Read what :func:`export_scene` wrote (the mesh stays on disk)."""
    paths = scene_paths(root, scene_id)
    scene = Scene.from_file(paths["description"])
    sdf = SDFGrid.from_files(paths["sdf_npy"], paths["sdf_json"])
    cloud = np.load(paths["cloud"]).astype(np.float32)
    return ExportedScene(scene, sdf, cloud, paths)


def main(argv=None) -> int:
    """``python -m demos_ros.core.world.export --kind room --seeds 0 9 --out DIR``"""
    ap = argparse.ArgumentParser(description="write generated scenes in the PROX-like folder layout")
    ap.add_argument("--kind", default="room", choices=["room", "hall", "street"])
    ap.add_argument("--seeds", type=int, nargs=2, default=(0, 0), metavar=("FIRST", "LAST"))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--occlusion", action="store_true", help="scan only what the scene's sensor sees")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log = logging.getLogger("demos_ros.world.export")
    cfg = WorldConfig.from_config()
    for seed in range(a.seeds[0], a.seeds[1] + 1):
        ex = export_scene(generate_scene(seed, a.kind, cfg), a.out, cfg, scan_seed=seed,
                          occlusion=True if a.occlusion else None)
        log.info("%s: %d objects, %d scan points, SDF %d^3 -> %s", ex.scene.scene_id, len(ex.scene.objects),
                 len(ex.cloud), ex.sdf.dim, a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
