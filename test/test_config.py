"""The typed config loader: strict, with messages that name the file and the key; one
``from_config`` signature; one source per threshold."""
import ast
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import pytest
import yaml

from demos_ros.core.config import ConfigError, check_range, load_section, shipped_config_files


@dataclass(frozen=True)
class Inner:
    size: tuple[float, float] = (1.0, 2.0)


@dataclass(frozen=True)
class Demo:
    k: int = 60                      # horizon
    rate: float = 30.0
    name: str = "demo"
    flag: bool = False
    limit: Optional[float] = None
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self):
        if self.k <= 0:
            raise ValueError(f"k must be positive, got {self.k}")


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_values_types_and_nesting(tmp_path):
    p = write(tmp_path, "a.yaml", "demo:\n  k: 30\n  rate: 15\n  limit: 0.5\n  inner: {size: [0.5, 3]}\n")
    cfg = load_section(Demo, "demo", [p])
    assert cfg == Demo(k=30, rate=15.0, limit=0.5, inner=Inner((0.5, 3.0)))
    assert isinstance(cfg.rate, float) and isinstance(cfg.inner.size, tuple)
    assert load_section(Demo, "absent", [p]) == Demo()            # missing section: defaults
    assert load_section(Demo, "demo", [p], overrides={"k": 5}).k == 5


@pytest.mark.parametrize("text, message", [
    ("demo:\n  kk: 3\n", "unknown key(s) ['kk']; valid keys are"),
    ("demo:\n  k: 2.5\n", "demo.k: expected an integer"),
    ("demo:\n  flag: 1\n", "demo.flag: expected true/false"),
    ("demo:\n  inner: {size: [1]}\n", "demo.inner.size: expected 2 items"),
    ("demo:\n  k: -1\n", "k must be positive"),
    ("demo: [1, 2]\n", "section must be a mapping"),
    ("demo: {k: [\n", "not valid YAML"),
])
def test_bad_files_are_rejected_with_file_and_key(tmp_path, text, message):
    p = write(tmp_path, "bad.yaml", text)
    with pytest.raises(ConfigError) as err:
        load_section(Demo, "demo", [p])
    assert message in str(err.value) and "bad.yaml" in str(err.value)


def test_a_section_lives_in_one_file_only(tmp_path):
    a, b = write(tmp_path, "a.yaml", "demo: {k: 1}\n"), write(tmp_path, "b.yaml", "demo: {k: 2}\n")
    with pytest.raises(ConfigError, match="defined in both"):
        load_section(Demo, "demo", [a, b])
    with pytest.raises(ConfigError, match="does not exist"):
        load_section(Demo, "demo", [tmp_path / "missing.yaml"])


def test_shipped_files_have_distinct_sections():
    files = shipped_config_files()
    assert {f.stem for f in files} >= {"perception", "body_model", "annotation", "world", "motion", "dataset"}
    load_section(Demo, "not_a_section", files)   # reads every file: no duplicate section, all valid YAML


def test_check_range():
    check_range("speed", (0.5, 1.6), 0.1)
    with pytest.raises(ValueError, match="speed: expected 0.1 <= low <= high"):
        check_range("speed", (1.6, 0.5), 0.1)


# ---------------------------------------------------------------- one from_config for all
CORE = Path(__file__).resolve().parents[1] / "demos_ros" / "core"


def _from_config_definitions():
    """(file:line Class, ast.arguments) of every ``from_config`` defined in the core."""
    for path in sorted(CORE.rglob("*.py")):
        for cls in ast.walk(ast.parse(path.read_text())):
            if isinstance(cls, ast.ClassDef):
                for fn in cls.body:
                    if isinstance(fn, ast.FunctionDef) and fn.name == "from_config":
                        yield f"{path.relative_to(CORE)}:{fn.lineno} {cls.name}", fn


def test_every_from_config_has_the_one_signature():
    """from_config(cls, paths=None, **overrides), a classmethod, everywhere (core/config.py)."""
    found = list(_from_config_definitions())
    assert len(found) >= 9          # seven config classes, BodyModel, MotionGenerator
    bad = []
    for where, fn in found:
        a = fn.args
        ok = ([x.arg for x in a.args] == ["cls", "paths"] and len(a.defaults) == 1
              and isinstance(a.defaults[0], ast.Constant) and a.defaults[0].value is None
              and a.vararg is None and not a.kwonlyargs and a.kwarg is not None and a.kwarg.arg == "overrides"
              and any(isinstance(d, ast.Name) and d.id == "classmethod" for d in fn.decorator_list))
        if not ok:
            bad.append(where)
    assert bad == []


def test_from_config_overrides_replace_keys_of_the_own_section(tmp_path):
    from demos_ros.core.body.model import BodyModelConfig
    from demos_ros.core.procedural.config import MotionConfig
    from demos_ros.core.world.config import WorldConfig

    p = write(tmp_path, "m.yaml", "motion:\n  cadence_at_rest: 55.0\n  step_width: 0.2\n")
    cfg = MotionConfig.from_config([p], step_width=0.1)
    assert (cfg.cadence_at_rest, cfg.step_width) == (55.0, 0.1)                       # file, then override
    assert BodyModelConfig.from_config([], gender="female").gender == "female"
    assert WorldConfig.from_config(grid={"resolution": 0.2}).grid.resolution == 0.2
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['step_widht'\]"):
        MotionConfig.from_config([p], step_widht=0.1)


def test_contact_thresholds_have_one_source(tmp_path):
    """contact_distance / contact_speed are annotation keys only; the generator uses them."""
    from demos_ros.core.procedural.config import MotionConfig
    from demos_ros.core.procedural.generator import MotionGenerator

    sections = {f.stem: yaml.safe_load(f.read_text()) for f in shipped_config_files()}
    holders = sorted(name for name, doc in sections.items() for sec in (doc or {}).values()
                     if isinstance(sec, dict) and {"contact_distance", "contact_speed"} & set(sec))
    assert holders == ["annotation"]
    m = write(tmp_path, "m.yaml", "motion:\n  contact_distance: 0.03\n")
    with pytest.raises(ConfigError, match="unknown key"):
        MotionConfig.from_config([m])
    a = write(tmp_path, "a.yaml", "annotation:\n  contact_distance: 0.03\n  contact_speed: 0.3\n")
    gen = MotionGenerator.from_config([a])
    assert (gen.contact.contact_distance, gen.contact.contact_speed) == (0.03, 0.3)
