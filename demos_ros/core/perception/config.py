"""Settings of projection-based local scene perception (PBLSP, paper §3.2).

Loaded from the ``perception`` section of ``config/perception.yaml``::

    cfg = PerceptionConfig.from_config()          # shipped defaults
    cfg = load_section(PerceptionConfig, "perception", paths=[my_yaml])

Field names follow the paper's symbols (K1, L1, L2, K2, S, M, C0).
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Iterable, Optional

from demos_ros.core.config import load_section

#: Upper bound of ``PerceptionConfig.max_coordinate`` (m): float32 squared
#: distances between two points within it stay finite (3 (2e18)^2 < 3.4e38).
MAX_COORDINATE_LIMIT = 1.0e18


@dataclasses.dataclass(frozen=True)
class PerceptionConfig:
    # --- Spherical Angular Perception (SAP) ---------------------------------
    #: K1: number of scene points nearest to the root used for SAP (paper: 2500).
    K1: int = 2500
    #: L1: longitude bins around world z, measured from the body heading (paper: 36, 10 deg).
    L1: int = 36
    #: L2: latitude bins from -90 to +90 deg (paper: 18, 10 deg).
    L2: int = 18
    #: Angular depth (m) written to SAP bins that received no point (the paper's
    #: z-buffer default is +inf; a network needs a finite value, the mask says
    #: which bins are empty).  5 m lies beyond the K1 radius of room scans at
    #: the default voxel size (about 1.8 m, see bench/perception.py).
    sap_empty_depth: float = 5.0

    # --- BEV Elevation Perception (BEP) -------------------------------------
    #: K2: number of scene points nearest to the root used for BEP (paper: 20000).
    K2: int = 20000
    #: S: side of the body-centred BEV square in metres (paper: 8.2).
    S: float = 8.2
    #: M: bins per side of the BEV square, cell = S / M (paper: 41, i.e. 0.2 m).
    M: int = 41
    #: C0: elevation offset, B = C0 - D (paper: 0.8).
    C0: float = 0.8
    #: True: BEV axes turn with the body (row index = forward, column = left);
    #: False: world-aligned (row index = world +x, column = world +y).  The
    #: paper's map is body-centred; heading alignment matches SAP.
    heading_aligned_bev: bool = True
    #: Height (m) of the virtual top-down camera plane above the root:
    #: D = (z_root + bev_camera_offset) - z.  0 puts the camera at the root.
    bev_camera_offset: float = 0.0
    #: Head clearance (m) above the camera plane.  Points higher than
    #: camera + clearance (ceilings, lamps, door lintels) are ignored, so they
    #: cannot blind the map; points between the camera plane and that height
    #: are obstacles the body would hit and get D = 0 (elevation C0, the
    #: highest the map shows).  0 ignores every point above the camera plane.
    #: 0.9 m: a standing pelvis is ~0.95 m above the floor, the head ~0.8 m
    #: above the pelvis; ceilings (>= 2.2 m) stay above it.
    bev_clearance: float = 0.9
    #: BEV depth D (m) written to empty bins (no scene point seen there); their
    #: elevation is C0 - bep_empty_depth (-1.2 m by default: reads as a drop,
    #: never as walkable floor).  The mask says which bins are empty.
    bep_empty_depth: float = 2.0

    # --- Density and index (once per cloud) ---------------------------------
    #: Voxel edge (m) of the down-sampling applied once to every incoming
    #: cloud (one input point kept per occupied voxel); 0 disables it.  The
    #: paper's K1/K2 assume its scenes' density: the K2 = 20 000 nearest
    #: points should reach the S/2 = 4.1 m border of the BEV square.  A raw
    #: 1 M-point room scan gives r(K2) = 1.3 m (5 % of the square seen); in
    #: the benchmark rooms (8 x 6 x 2.6 m with ceiling and furniture, from
    #: 100 k to 1 M points) 0.1 m voxels give r(K2) = 4.0 m and
    #: r(K1) = 1.8 m, 0.07 m only r(K2) = 2.9 m (bench/perception.py,
    #: voxel sweep).  The kept point of a voxel may sit up to one voxel below
    #: a surface's top at its border (box edges), never inside a top face.
    voxel_size: float = 0.1
    #: Above this many voxel cells over the cloud's bounding box, down-sampling
    #: uses a sort instead of a dense bit grid (one bit per cell: 2**28 cells
    #: are 32 MB; keeps memory bounded for very large scenes).
    voxel_dense_max_cells: int = 2**28
    #: Edge (m) of the 2-D (x, y) grid that indexes the cloud for k-nearest
    #: queries; None picks about a third of the expected K2 radius.
    index_cell_size: Optional[float] = None
    #: Largest |x|, |y|, |z| (m) of a cloud point or a body root.  A cloud
    #: with a finite coordinate beyond it is rejected (CloudError): such values
    #: come from a wrong ``is_bigendian`` flag or field offset, not from a
    #: scene, and float32 squared distances must stay finite (at most 1e18).
    #: Float32 resolves 8 mm at 1e5 m; shift georeferenced clouds (UTM) to a
    #: local frame rather than raising this.
    max_coordinate: float = 1.0e5

    def __post_init__(self) -> None:
        for name in ("K1", "L1", "L2", "K2", "M", "voxel_dense_max_cells"):
            value = getattr(self, name)
            if value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value}")
        if self.K1 > self.K2:
            raise ValueError(
                f"K1 ({self.K1}) must not exceed K2 ({self.K2}): the K1 SAP points are taken "
                "from the K2 BEP neighbourhood (paper: K1 = 2500, K2 = 20000)")
        for name in ("S", "sap_empty_depth", "bep_empty_depth"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value}")
        for name in ("C0", "bev_camera_offset"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")
        if not (math.isfinite(self.bev_clearance) and self.bev_clearance >= 0):
            raise ValueError(f"bev_clearance must be >= 0, got {self.bev_clearance}")
        if not (math.isfinite(self.voxel_size) and self.voxel_size >= 0):
            raise ValueError(f"voxel_size must be >= 0 (0 disables down-sampling), got {self.voxel_size}")
        if self.index_cell_size is not None and not (
            math.isfinite(self.index_cell_size) and self.index_cell_size > 0
        ):
            raise ValueError(f"index_cell_size must be positive or null, got {self.index_cell_size}")
        if not (math.isfinite(self.max_coordinate) and 0 < self.max_coordinate <= MAX_COORDINATE_LIMIT):
            raise ValueError(
                f"max_coordinate must be in (0, {MAX_COORDINATE_LIMIT:g}] m, got {self.max_coordinate}")

    @property
    def cell(self) -> float:
        """BEV bin edge in metres (S / M; 0.2 m in the paper)."""
        return self.S / self.M

    @property
    def L3(self) -> int:
        """BEV bins per side including the padding ring (M + 2)."""
        return self.M + 2

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "PerceptionConfig":
        """Load section ``perception`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "perception", paths, overrides)
