"""Scene description: frozen dataclasses of primitives, objects and doors, JSON I/O.

Conventions (REP-103): metres, z up, the floor of a room at z = 0.  A
furniture object's local frame has +x pointing to its *front* (the way a
person sitting on it faces, the foot end of a bed), +y to its left, and
``yaw`` turns local +x into the world.  ``size`` is the object's extent
along local (x, y, z).

Every solid is made of convex, closed primitives (boxes and vertical
cylinders) in world coordinates.  Primitives of one object may touch or
overlap; the mesh/SDF code treats each primitive as its own closed solid.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal, Optional

SHAPES = ("box", "cylinder")

#: Object kinds and what they are for.  Walkable kinds provide floor height.
WALKABLE_KINDS = frozenset({"floor", "landing", "platform", "step", "road", "kerb", "sidewalk"})
FURNITURE_KINDS = frozenset({"table", "chair", "sofa", "bed", "shelf", "column", "bench"})
STRUCTURE_KINDS = frozenset({"wall", "ceiling", "facade", "pole", "car"})
OBJECT_KINDS = WALKABLE_KINDS | FURNITURE_KINDS | STRUCTURE_KINDS
SEAT_KINDS = frozenset({"chair", "sofa", "bench"})

SCENE_FORMAT_VERSION = 1


class SceneFormatError(ValueError):
    """A scene description (JSON) is malformed; the message names the field."""


Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


def _vec(values, n: int, where: str) -> tuple[float, ...]:
    vals = tuple(float(v) for v in values)
    if len(vals) != n:
        raise SceneFormatError(f"{where}: expected {n} numbers, got {len(vals)}")
    return vals


@dataclass(frozen=True)
class Primitive:
    """A convex closed solid in world coordinates.

    ``shape == "box"``: ``size`` is the full extent along the box's local
    axes, the box turned by ``yaw`` about z through ``center``.
    ``shape == "cylinder"``: a vertical cylinder, ``size = (diameter,
    diameter, height)``; ``yaw`` is ignored.
    """

    shape: Literal["box", "cylinder"]
    center: Vec3
    size: Vec3
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise SceneFormatError(f"primitive shape {self.shape!r} is not one of {SHAPES}")
        object.__setattr__(self, "center", _vec(self.center, 3, "primitive.center"))
        object.__setattr__(self, "size", _vec(self.size, 3, "primitive.size"))
        object.__setattr__(self, "yaw", float(self.yaw))
        if min(self.size) <= 0:
            raise SceneFormatError(f"primitive size must be positive, got {self.size}")

    @property
    def z_range(self) -> tuple[float, float]:
        return (self.center[2] - self.size[2] / 2, self.center[2] + self.size[2] / 2)


@dataclass(frozen=True)
class SceneObject:
    """One object: its kind, pose, overall size and the primitives it is made of.

    ``position`` is the centre of the object's footprint on its base
    (z = the bottom of the object).  ``seat_height`` is set for seats
    (chairs, sofas, benches) and beds (the mattress top).
    """

    id: int
    kind: str
    position: Vec3
    yaw: float
    size: Vec3
    parts: tuple[Primitive, ...]
    seat_height: Optional[float] = None

    def __post_init__(self) -> None:
        if self.kind not in OBJECT_KINDS:
            raise SceneFormatError(f"object kind {self.kind!r} is not one of {sorted(OBJECT_KINDS)}")
        object.__setattr__(self, "id", int(self.id))
        object.__setattr__(self, "position", _vec(self.position, 3, f"object {self.id}.position"))
        object.__setattr__(self, "size", _vec(self.size, 3, f"object {self.id}.size"))
        object.__setattr__(self, "yaw", float(self.yaw))
        object.__setattr__(self, "parts", tuple(self.parts))
        if self.seat_height is not None:
            object.__setattr__(self, "seat_height", float(self.seat_height))
        if not self.parts:
            raise SceneFormatError(f"object {self.id} ({self.kind}) has no primitives")

    @property
    def walkable(self) -> bool:
        return self.kind in WALKABLE_KINDS


@dataclass(frozen=True)
class Door:
    """A door opening: centre on the wall's centre line at floor level, width,
    height, and ``yaw`` of the direction that leads out of the room."""

    center: Vec2
    width: float
    height: float
    yaw: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec(self.center, 2, "door.center"))
        object.__setattr__(self, "width", float(self.width))
        object.__setattr__(self, "height", float(self.height))
        object.__setattr__(self, "yaw", float(self.yaw))


@dataclass(frozen=True)
class Scene:
    """A whole scene.

    ``bounds`` = (xmin, ymin, xmax, ymax) of everything that matters (floor,
    landings, walls); ``height`` the top of the scene's interesting volume
    (ceiling or facade top).  ``sensor`` is the default scan viewpoint.
    """

    scene_id: str
    kind: Literal["room", "street"]
    seed: int
    bounds: tuple[float, float, float, float]
    height: float
    objects: tuple[SceneObject, ...]
    doors: tuple[Door, ...] = ()
    sensor: Vec3 = (0.0, 0.0, 1.5)
    version: int = SCENE_FORMAT_VERSION

    def __post_init__(self) -> None:
        if self.kind not in ("room", "street"):
            raise SceneFormatError(f"scene kind {self.kind!r} must be 'room' or 'street'")
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "bounds", _vec(self.bounds, 4, "scene.bounds"))
        object.__setattr__(self, "height", float(self.height))
        object.__setattr__(self, "objects", tuple(self.objects))
        object.__setattr__(self, "doors", tuple(self.doors))
        object.__setattr__(self, "sensor", _vec(self.sensor, 3, "scene.sensor"))
        ids = [o.id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise SceneFormatError(f"scene {self.scene_id}: object ids are not unique")

    # ------------------------------------------------------------------ access
    def primitives(self) -> list[Primitive]:
        """All primitives in object order."""
        return [p for o in self.objects for p in o.parts]

    def objects_of(self, *kinds: str) -> list[SceneObject]:
        return [o for o in self.objects if o.kind in kinds]

    def object(self, object_id: int) -> SceneObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(f"scene {self.scene_id} has no object {object_id}")

    # --------------------------------------------------------------------- I/O
    def to_dict(self) -> dict:
        return asdict(self)

    def to_json(self) -> str:
        """JSON text; floats are written with ``repr`` so reloading is exact."""
        return json.dumps(self.to_dict(), indent=1)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_json())
        return path

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        try:
            version = int(data.get("version", SCENE_FORMAT_VERSION))
            if version != SCENE_FORMAT_VERSION:
                raise SceneFormatError(
                    f"scene format version {version} is not supported (expected "
                    f"{SCENE_FORMAT_VERSION}); regenerate the scene from its seed"
                )
            objects = tuple(
                SceneObject(
                    id=o["id"], kind=o["kind"], position=o["position"], yaw=o["yaw"],
                    size=o["size"], seat_height=o.get("seat_height"),
                    parts=tuple(Primitive(**p) for p in o["parts"]),
                )
                for o in data["objects"]
            )
            doors = tuple(Door(**d) for d in data.get("doors", ()))
            return cls(
                scene_id=data["scene_id"], kind=data["kind"], seed=data["seed"],
                bounds=data["bounds"], height=data["height"], objects=objects,
                doors=doors, sensor=data["sensor"], version=version,
            )
        except KeyError as exc:
            raise SceneFormatError(f"scene description lacks the field {exc}") from exc
        except TypeError as exc:
            raise SceneFormatError(f"scene description has an unexpected field: {exc}") from exc

    @classmethod
    def from_json(cls, text: str) -> "Scene":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SceneFormatError(f"scene description is not valid JSON: {exc}") from exc
        return cls.from_dict(data)

    @classmethod
    def from_file(cls, path: str | Path) -> "Scene":
        return cls.from_json(Path(path).read_text())
