"""Network checkpoints: weights with the config they were built from, checked by sha256.

File layout (one file, ``*.pt`` by convention)::

    b"DEMOSNET 1 <sha256 hex of the payload>\\n"  +  payload

where the payload is a ``torch.save`` of ``{"kind": class name, "config":
NetsConfig as a dict, "state_dict": ..., "dtype": "float32" | "float16",
"meta": {...}}``.  With ``half=True`` floating-point weights are stored as
float16 (half the size) and widened to float32 on load.  Loading reads the
payload with ``torch.load(weights_only=True)`` only after its checksum
matched; a missing, truncated, corrupt or mismatched file raises
:class:`CheckpointError` naming the file.

    save_network(net, "/tmp/routenet.pt", half=True)        # net built by RouteNet.build / from_config
    net = RouteNet.from_checkpoint("/tmp/routenet.pt")      # same architecture, same weights
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import os
from pathlib import Path
from typing import Any, Iterable, Optional, TypeVar

import torch

from demos_ros.core.config import ConfigError, from_dict
from demos_ros.core.nets.config import NetsConfig

__all__ = ["CheckpointError", "MAGIC", "load_network", "read_checkpoint", "save_network"]

MAGIC = b"DEMOSNET"
VERSION = 1
N = TypeVar("N", bound=torch.nn.Module)


class CheckpointError(ValueError):
    """A network checkpoint is missing, corrupt or for another network (the message names the file)."""


def save_network(net: torch.nn.Module, path: os.PathLike | str, config: Optional[NetsConfig] = None,
                 half: bool = False, meta: Optional[dict] = None) -> Path:
    """Write ``net``'s weights and ``config`` (default: ``net.config``, set by ``build``) to ``path``."""
    cfg = config if config is not None else getattr(net, "config", None)
    if not isinstance(cfg, NetsConfig):
        raise CheckpointError(f"{path}: no NetsConfig to store; build the network with .build(cfg) / "
                              ".from_config() or pass config=")
    state = {k: (v.detach().to(torch.float16) if half and v.is_floating_point() else v.detach()).cpu().clone()
             for k, v in net.state_dict().items()}
    buf = io.BytesIO()
    torch.save({"kind": type(net).__name__, "config": dataclasses.asdict(cfg), "state_dict": state,
                "dtype": "float16" if half else "float32", "meta": dict(meta or {})}, buf)
    payload = buf.getvalue()
    header = b"%s %d %s\n" % (MAGIC, VERSION, hashlib.sha256(payload).hexdigest().encode())
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(header + payload)
    tmp.replace(path)
    return path


def read_checkpoint(path: os.PathLike | str) -> dict[str, Any]:
    """The checked contents of a checkpoint file: ``kind``, ``config`` (a NetsConfig),
    ``state_dict`` (float32), ``dtype`` (as stored) and ``meta``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"network checkpoint {path} does not exist")
    data = path.read_bytes()
    head, sep, payload = data.partition(b"\n")
    parts = head.split(b" ")
    if not sep or len(parts) != 3 or parts[0] != MAGIC:
        raise CheckpointError(f"{path}: not a demos_ros network checkpoint (no {MAGIC.decode()} header)")
    if parts[1] != str(VERSION).encode():
        raise CheckpointError(f"{path}: checkpoint version {parts[1].decode(errors='replace')}, this code reads "
                              f"version {VERSION}")
    digest = hashlib.sha256(payload).hexdigest()
    if digest != parts[2].decode(errors="replace"):
        raise CheckpointError(f"{path}: sha256 mismatch (stored {parts[2][:16].decode(errors='replace')}..., "
                              f"file {digest[:16]}...): the file is corrupt or truncated; copy it again")
    try:
        blob = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
        cfg = from_dict(NetsConfig, blob["config"], f"{path}:config")
        state = {k: (v.float() if v.is_floating_point() else v) for k, v in blob["state_dict"].items()}
    except (ConfigError, KeyError, TypeError, RuntimeError) as exc:
        raise CheckpointError(f"{path}: unreadable contents ({type(exc).__name__}: {exc})") from exc
    return {"kind": blob["kind"], "config": cfg, "state_dict": state, "dtype": blob.get("dtype"),
            "meta": blob.get("meta", {})}


def load_network(path: os.PathLike | str, cls: type[N]) -> N:
    """Build ``cls`` from the stored config and load the stored weights (eval mode)."""
    ck = read_checkpoint(path)
    if ck["kind"] != cls.__name__:
        raise CheckpointError(f"{path}: holds a {ck['kind']}, not a {cls.__name__}")
    net = cls.build(ck["config"])
    try:
        net.load_state_dict(ck["state_dict"])
    except RuntimeError as exc:
        raise CheckpointError(f"{path}: weights do not fit {cls.__name__} built from the stored config: "
                              f"{str(exc).splitlines()[0]}") from exc
    return net.eval()


class ConfiguredNetwork:
    """The loading classmethods of a network class that defines ``build(cls, cfg: NetsConfig)``."""

    @classmethod
    def from_config(cls, paths: Iterable[os.PathLike | str] | None = None, **overrides):
        """Build from section ``nets`` of the config files (overrides: its keys)."""
        return cls.build(NetsConfig.from_config(paths, **overrides))

    @classmethod
    def from_checkpoint(cls, path: os.PathLike | str):
        """Load a network written by :func:`save_network` (checksum checked)."""
        return load_network(path, cls)
