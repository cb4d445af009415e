"""Typed configuration: dataclasses loaded strictly from ``config/*.yaml``.

Every part of the core declares its settings as a frozen dataclass whose
fields carry defaults (the paper's values) and a comment saying what they
mean.  The YAML files under ``config/`` hold one top-level mapping per
section, e.g.::

    perception:
      sap_points: 2500

``load_section(PerceptionConfig, "perception", paths)`` builds the dataclass
from that section.  Unknown keys, wrong types and missing files raise
:class:`ConfigError` with the file, the key path and what to do.  Nested
dataclasses, tuples and ``Optional`` fields are supported.

One signature: ``from_config``
------------------------------
Every config class (``WorldConfig``, ``PerceptionConfig``, ``AnnotationConfig``,
``MotionConfig``, ``DatasetConfig``, ``BodyModelConfig``, ``PriorTrainConfig``)
and every builder configured by the files (``BodyModel``, ``MotionGenerator``)
has the one classmethod::

    X.from_config(paths=None, **overrides)

``paths`` are the YAML files to read (None: every shipped ``config/*.yaml``,
see :func:`shipped_config_files`); ``overrides`` replace keys of the class's
own section after the files are read, with the same strict checks (a builder's
own section is that of its settings: ``body_model`` for ``BodyModel``,
``motion`` for ``MotionGenerator``; the other sections it needs come from the
same ``paths``).  Only entry points (command lines, ROS nodes, benchmarks)
call ``from_config``; library code takes the typed objects they build, or the
dataclass defaults (``WorldConfig()``), and reads no file itself.
"""
from __future__ import annotations

import dataclasses
import os
import types
import typing
from pathlib import Path
from typing import Any, Iterable, Mapping, TypeVar, Union

import yaml

T = TypeVar("T")

#: Directory of the YAML files shipped with the package (source checkout or
#: ``share/demos_ros/config`` of an installed tree).
def default_config_dir() -> Path:
    """Return the directory holding the shipped ``*.yaml`` files."""
    env = os.environ.get("DEMOS_ROS_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    source_tree = here.parent.parent / "config"
    if source_tree.is_dir():
        return source_tree
    # Installed layout: <prefix>/lib/python3.X/site-packages/demos_ros/core
    prefix = here.parents[4]
    return prefix / "share" / "demos_ros" / "config"


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message says where and why."""


def check_range(name: str, rng: tuple[float, float], low: float = 0.0) -> None:
    """Validate a ``(low, high)`` range field: ``low_bound <= low <= high``.

    For ``__post_init__`` of config dataclasses; raises ValueError naming the field.
    """
    lo, hi = rng
    if not (low <= lo <= hi):
        raise ValueError(f"{name}: expected {low} <= low <= high, got {rng}")


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, where: str) -> Any:
    """Check/convert one YAML value to the annotated type ``tp``."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return value
    if origin is Union or origin is types.UnionType:
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{where}: {value!r} matches none of {tp}: {'; '.join(errors)}")
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{where}: {value!r} is not one of {list(allowed)}")
        return value
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(f"{where}: expected {len(args)} items, got {len(value)}")
            items = [_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args))]
        else:
            item_tp = args[0] if args else Any
            items = [_convert(v, item_tp, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping for {_type_name(tp)}, got {value!r}")
        return from_dict(tp, value, where)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    return value


def from_dict(cls: type[T], data: Mapping[str, Any], where: str = "") -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys are rejected."""
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"{where or _type_name(cls)}: unknown key(s) {unknown}; "
            f"valid keys are {sorted(fields)}"
        )
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _convert(value, hints[name], f"{where}.{name}" if where else name)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:  # __post_init__ validation
        raise ConfigError(f"{where or _type_name(cls)}: {exc}") from exc


def read_yaml_sections(paths: Iterable[os.PathLike | str]) -> dict[str, tuple[Path, Any]]:
    """Read YAML files and return ``{section: (file, mapping)}``.

    A section may appear in one file only, so that there is one place to
    change each value.
    """
    sections: dict[str, tuple[Path, Any]] = {}
    for p in paths:
        path = Path(p)
        if not path.is_file():
            raise ConfigError(f"config file {path} does not exist")
        try:
            doc = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
        if not isinstance(doc, Mapping):
            raise ConfigError(f"{path}: top level must be a mapping of sections")
        for key, value in doc.items():
            if key in sections:
                raise ConfigError(
                    f"section '{key}' is defined in both {sections[key][0]} and {path}"
                )
            sections[key] = (path, value)
    return sections


def shipped_config_files() -> list[Path]:
    """All ``*.yaml`` files of the shipped config directory, sorted."""
    return sorted(default_config_dir().glob("*.yaml"))


def load_section(
    cls: type[T],
    section: str,
    paths: Iterable[os.PathLike | str] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> T:
    """Load one section into dataclass ``cls``.

    ``paths`` defaults to every shipped ``config/*.yaml``.  A section missing
    from all files gives the dataclass defaults.  ``overrides`` are applied
    on top (same strict checking).  A dotted name reads a mapping nested in a
    section: ``"train.prior"`` is the ``prior`` key of section ``train``.
    """
    files = list(paths) if paths is not None else shipped_config_files()
    sections = read_yaml_sections(files)
    data: dict[str, Any] = {}
    where = section
    top, *keys = section.split(".")
    if top in sections:
        path, value = sections[top]
        where = f"{path}:{top}"
        for key in keys:
            if value is not None and not isinstance(value, Mapping):
                raise ConfigError(f"{where}: section must be a mapping")
            value = (value or {}).get(key)
            where = f"{where}.{key}"
        if value is not None and not isinstance(value, Mapping):
            raise ConfigError(f"{where}: section must be a mapping")
        data.update(value or {})
    if overrides:
        data.update(overrides)
    return from_dict(cls, data, where)


def load_section_merged(cls: type[T], section: str, paths: Iterable[os.PathLike | str] | None = None,
                        overrides: Mapping[str, Any] | None = None) -> T:
    """:func:`load_section` where an override of a sub-mapping is merged into the file's one:
    ``scene={"use_sap": False}`` changes that key of section ``nets``' ``scene`` only."""
    files = list(paths) if paths is not None else shipped_config_files()
    entry = read_yaml_sections(files).get(section)
    data = entry[1] if entry is not None and isinstance(entry[1], Mapping) else {}
    merged = {k: ({**data.get(k, {}), **v} if isinstance(v, Mapping) and isinstance(data.get(k), Mapping) else v)
              for k, v in (overrides or {}).items()}
    return load_section(cls, section, files, merged)
