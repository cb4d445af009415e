"""The rosbags type store for bags holding demos_ros messages.

:func:`project_typestore` is rosbags' ROS 2 Kilted store with the project's own
message types (``demos_ros/msg/BodyFrame``, ``Motion``) registered from their
``.msg`` text, so that rosbags writes their definitions and RIHS01 hashes into
a bag (equal to rosidl's, test_bag.py checks it) and can decode them without
the compiled messages.  The ``.msg`` files are taken from the source tree next
to this package when it has one, else from ``share/demos_ros/msg`` of the
ament index.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

PACKAGE = "demos_ros"
MESSAGES = ("BodyFrame", "Motion")


class MessageDefinitionError(FileNotFoundError):
    """The project's .msg files cannot be found."""


def msg_dir() -> Path:
    """The directory holding the project's .msg files (source tree first, then the install)."""
    source = Path(__file__).resolve().parents[2] / "msg"
    if all((source / f"{m}.msg").is_file() for m in MESSAGES):
        return source
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory(PACKAGE)) / "msg"
    except PackageNotFoundError as exc:
        raise MessageDefinitionError(
            f"no {', '.join(MESSAGES)} .msg files in {source} and {PACKAGE} is not in the ament index "
            "(set AMENT_PREFIX_PATH to the install prefix)") from exc
    if not all((share / f"{m}.msg").is_file() for m in MESSAGES):
        raise MessageDefinitionError(f"the .msg files of {', '.join(MESSAGES)} are missing from {share}")
    return share


@lru_cache(maxsize=1)
def project_typestore():
    """rosbags' ROS 2 Kilted type store plus ``demos_ros/msg/*`` (built once per process)."""
    store = get_typestore(Stores.ROS2_KILTED)
    folder = msg_dir()
    for name in MESSAGES:
        store.register(get_types_from_msg((folder / f"{name}.msg").read_text(), f"{PACKAGE}/msg/{name}"))
    return store
