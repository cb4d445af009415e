"""The typed config loader: strict, with messages that name the file and the key."""
from dataclasses import dataclass, field
from typing import Optional

import pytest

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
