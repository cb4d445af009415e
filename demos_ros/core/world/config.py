"""Settings of the synthetic world (section ``world`` of ``config/world.yaml``).

Every field has a documented default; lengths are metres, angles radians,
times seconds.  Ranges are ``(low, high)`` tuples sampled uniformly.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Iterable

from demos_ros.core.constants import FPS
from demos_ros.core.config import check_range, load_section


@dataclass(frozen=True)
class RoomConfig:
    """Procedural indoor rooms."""

    width: tuple[float, float] = (5.0, 9.0)      # interior extent along x
    depth: tuple[float, float] = (4.5, 8.0)      # interior extent along y
    height: tuple[float, float] = (2.5, 3.0)     # floor to ceiling
    wall_thickness: float = 0.12
    ceiling_probability: float = 0.5             # a closed ceiling slab (scans from below see it)
    doors: tuple[int, int] = (1, 2)              # number of door openings (inclusive)
    door_width: tuple[float, float] = (0.9, 1.1)
    door_height: float = 2.1
    landing_depth: float = 1.6                   # walkable floor patch outside every door
    tables: tuple[int, int] = (0, 2)
    chairs: tuple[int, int] = (1, 4)
    sofas: tuple[int, int] = (0, 1)
    beds: tuple[int, int] = (0, 1)
    shelves: tuple[int, int] = (0, 2)
    columns: tuple[int, int] = (0, 1)
    platform_probability: float = 0.3            # a raised platform with one step
    furniture_gap: float = 0.08                  # min footprint gap between furniture
    placement_tries: int = 60                    # rejection-sampling tries per item
    min_free_fraction: float = 0.3               # of the interior floor, after inflation

    def __post_init__(self) -> None:
        for name in ("width", "depth", "height", "door_width"):
            check_range(name, getattr(self, name), 0.1)
        for name in ("doors", "tables", "chairs", "sofas", "beds", "shelves", "columns"):
            check_range(name, getattr(self, name), 0)
        if self.doors[0] < 1:
            raise ValueError("doors: a room needs at least one door opening")
        if self.doors[1] > 4:
            raise ValueError("doors: at most one door per wall (4)")
        if not (0.0 <= self.ceiling_probability <= 1.0 and 0.0 <= self.platform_probability <= 1.0):
            raise ValueError("probabilities must lie in [0, 1]")
        if self.door_height >= self.height[0]:
            raise ValueError("door_height must be below the lowest room height")


@dataclass(frozen=True)
class StreetConfig:
    """Procedural outdoor street along the x axis."""

    length: tuple[float, float] = (24.0, 36.0)
    road_width: tuple[float, float] = (6.0, 7.5)
    sidewalk_width: tuple[float, float] = (2.0, 3.5)
    kerb_height: float = 0.15                    # sidewalk top above the road
    kerb_width: float = 0.2
    facade_height: float = 6.0                   # building walls behind the sidewalks
    pole_spacing: tuple[float, float] = (7.0, 11.0)
    parked_car_probability: float = 0.5          # per parking slot of ~6 m
    benches: tuple[int, int] = (0, 2)

    def __post_init__(self) -> None:
        for name in ("length", "road_width", "sidewalk_width", "pole_spacing"):
            check_range(name, getattr(self, name), 0.1)
        check_range("benches", self.benches, 0)


@dataclass(frozen=True)
class GridConfig:
    """2-D walkable floor grid used by the planner and semantics."""

    resolution: float = 0.1        # cell side
    body_radius: float = 0.25      # obstacle inflation for a walking adult
    step_max: float = 0.2          # largest walkable height change between neighbouring cells
    head_clearance: float = 2.0    # obstacles below floor + this block walking

    def __post_init__(self) -> None:
        if self.resolution <= 0 or self.body_radius < 0 or self.step_max < 0:
            raise ValueError("grid resolution must be > 0, body_radius and step_max >= 0")


@dataclass(frozen=True)
class PlannerConfig:
    """A* path planning on the walkable grid."""

    spacing: float = 0.1           # resampling distance of the returned polyline
    smoothing_iterations: int = 2  # corner-cutting passes, each checked collision-free
    snap_radius: float = 0.4       # start/goal moved to the nearest free cell within this
    turn_radius: float = 0.6       # m, corners rounded by arcs of up to this radius (collision-free;
                                   # heading <= 10 deg/frame at 1.6 m/s needs >= 0.3 m)

    def __post_init__(self) -> None:
        if self.spacing <= 0 or self.smoothing_iterations < 0 or self.snap_radius < 0 or self.turn_radius < 0:
            raise ValueError("planner: spacing > 0, smoothing_iterations >= 0, snap_radius >= 0, turn_radius >= 0")


@dataclass(frozen=True)
class ScanConfig:
    """Point cloud sampled like a scan of the scene mesh."""

    density: float = 400.0         # points per m^2 of visible surface
    noise: float = 0.005           # gaussian sensor noise (std, per axis)
    occlusion: bool = False        # keep only surfaces seen from the scene's sensor position
    occlusion_tolerance: float = 0.01  # a ray may stop this short of its point

    def __post_init__(self) -> None:
        if self.density <= 0 or self.noise < 0 or self.occlusion_tolerance < 0:
            raise ValueError("scan: density > 0, noise >= 0, occlusion_tolerance >= 0")


@dataclass(frozen=True)
class SDFConfig:
    """Signed distance grid in the PROX layout (cubic ``dim``^3 grid)."""

    dim: int = 128                 # PROX ships 256; 128 keeps a room under ~2 s
    margin: float = 0.3            # grid extends this far beyond the scene bounds
    max_height: float = 3.2        # the grid stops here (bodies live below it)

    def __post_init__(self) -> None:
        if self.dim < 2 or self.margin < 0 or self.max_height <= 0:
            raise ValueError("sdf: dim >= 2, margin >= 0, max_height > 0")


@dataclass(frozen=True)
class DynamicConfig:
    """Moving obstacles streamed with the scene cloud."""

    rate: float = FPS              # frames per second of the cloud stream
    density: float = 400.0         # points per m^2 on moving obstacles
    person_speed: float = 1.2      # stand-in people walk at this speed
    forklift_speed: float = 2.0
    car_speed: float = 5.0

    def __post_init__(self) -> None:
        if self.rate <= 0 or self.density <= 0:
            raise ValueError("dynamic: rate and density must be > 0")


@dataclass(frozen=True)
class WorldConfig:
    """All settings of ``demos_ros.core.world``."""

    room: RoomConfig = field(default_factory=RoomConfig)
    street: StreetConfig = field(default_factory=StreetConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    scan: ScanConfig = field(default_factory=ScanConfig)
    sdf: SDFConfig = field(default_factory=SDFConfig)
    dynamic: DynamicConfig = field(default_factory=DynamicConfig)

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides) -> "WorldConfig":
        """Load section ``world`` (defaults where the yaml is silent; see :mod:`demos_ros.core.config`)."""
        return load_section(cls, "world", paths, overrides)
