"""The core's floors: a module imports only from its own floor or the floors below.

The map (README "Layout"): constants, config, rotations, polyline, point_kernels, grid_kernels, record ->
body, perception, states -> world -> procedural -> dataset -> render ->
nets, train, eval -> synthesis; ``demos_ros.ros`` sits on top and nothing in
the core imports it.  Function-level imports of project modules are the usual
way an import cycle is hidden, so they are refused too.
"""
import ast
import sys
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[1] / "demos_ros" / "core"

FLOORS = [
    {"constants", "config", "rotations", "polyline", "point_kernels", "grid_kernels", "record"},
    {"body", "perception", "states", "frames"},
    {"world"},
    {"procedural"},
    {"dataset"},
    {"render"},
    {"nets", "train", "eval"},
    {"synthesis"},
]
FLOOR = {room: i for i, rooms in enumerate(FLOORS) for room in rooms}


def _room(module: str) -> str | None:
    """'demos_ros.core.world.dynamic' -> 'world'; None outside the core."""
    parts = module.split(".")
    if parts[:2] != ["demos_ros", "core"] or len(parts) < 3:
        return None
    return parts[2]


def _imports(tree: ast.AST, package: str):
    """(module, line, at top level) of every demos_ros import in a parsed file."""
    top_level = {id(n) for n in tree.body}
    for parent in ast.walk(tree):
        for node in ast.iter_child_nodes(parent):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                names = [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                if name.startswith("demos_ros"):
                    yield name, node.lineno, id(node) in top_level or isinstance(parent, (ast.If, ast.Try)) \
                        and id(parent) in top_level


def _core_files():
    return sorted(p for p in CORE.rglob("*.py"))


def _package_of(path: Path) -> str:
    rel = path.relative_to(CORE.parents[1]).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts) if path.name == "__init__.py" else ".".join(parts[:-1])


def test_every_core_room_is_on_a_floor():
    rooms = {p.name for p in CORE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    rooms |= {p.stem for p in CORE.glob("*.py") if p.stem != "__init__"}
    assert rooms - set(FLOOR) == set(), "put the new module on a floor of FLOORS (and in the README map)"


def test_nothing_in_the_core_imports_upwards_or_into_ros():
    bad = []
    for path in _core_files():
        here = _room(".".join(path.relative_to(CORE.parents[1]).with_suffix("").parts))
        for mod, line, _ in _imports(ast.parse(path.read_text()), _package_of(path)):
            where = f"{path.relative_to(CORE.parents[1])}:{line} imports {mod}"
            if mod.startswith("demos_ros.ros") or mod.startswith("demos_ros.msg"):
                bad.append(where + " (ROS from the core)")
                continue
            there = _room(mod)
            if here in FLOOR and there in FLOOR and FLOOR[there] > FLOOR[here]:
                bad.append(where + f" (floor {FLOOR[here]} -> {FLOOR[there]})")
    assert bad == []


def test_no_function_level_imports_of_project_modules():
    """A project module imported inside a function is how an import cycle hides."""
    bad = []
    for path in _core_files():
        if path.name == "__main__.py":
            continue
        for mod, line, top in _imports(ast.parse(path.read_text()), _package_of(path)):
            if not top:
                bad.append(f"{path.relative_to(CORE.parents[1])}:{line} imports {mod} inside a function")
    assert bad == []


@pytest.mark.parametrize("source, expect", [
    ("from demos_ros.core.dataset import format\n", "floor 2 -> 4"),
    ("def f():\n    from demos_ros.core.world import scene\n", "inside a function"),
])
def test_the_checks_catch_a_violation(tmp_path, monkeypatch, source, expect):
    """The rules above really fire: a world module importing the dataset, a hidden import."""
    fake_core = tmp_path / "demos_ros" / "core"
    (fake_core / "world").mkdir(parents=True)
    (fake_core / "__init__.py").write_text("")
    (fake_core / "world" / "__init__.py").write_text("")
    (fake_core / "world" / "bad.py").write_text(source)
    monkeypatch.setattr(sys.modules[__name__], "CORE", fake_core)
    check = (test_nothing_in_the_core_imports_upwards_or_into_ros if "floor" in expect
             else test_no_function_level_imports_of_project_modules)
    with pytest.raises(AssertionError, match=expect):
        check()
