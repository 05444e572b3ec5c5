"""The rosbags type store of this project: ROS 2 Jazzy types + interaction_segmenter_msgs.

The custom message definitions are registered at run time from their `.msg` files, so
bags can be written and read without the generated Python classes (offline analysis
and tests need no ROS graph). The `.msg` files are looked up where the interface
package installs them (`<prefix>/share/interaction_segmenter_msgs/msg`), falling back
to the source tree's `msg_defs/msg`.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_PACKAGE = "interaction_segmenter_msgs"
_SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def msg_definition_dir() -> Path:
    """The folder holding the interface package's `.msg` files."""
    prefixes = [sys.prefix, *os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)]
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / MSG_PACKAGE / "msg"
        if prefix and candidate.is_dir() and any(candidate.glob("*.msg")):
            return candidate
    if _SOURCE_MSG_DIR.is_dir():
        return _SOURCE_MSG_DIR
    raise FileNotFoundError(
        f"cannot find the {MSG_PACKAGE} .msg files (looked in <prefix>/share/{MSG_PACKAGE}/msg "
        f"for sys.prefix and AMENT_PREFIX_PATH, and in the source tree)"
    )


def custom_message_types() -> dict[str, str]:
    """ROS type name (e.g. `interaction_segmenter_msgs/msg/Constraint`) -> .msg text."""
    folder = msg_definition_dir()
    return {
        f"{MSG_PACKAGE}/msg/{path.stem}": path.read_text(encoding="utf-8")
        for path in sorted(folder.glob("*.msg"))
    }


@lru_cache(maxsize=1)
def project_typestore() -> Typestore:
    """ROS 2 Jazzy types plus this project's messages (cached: the store is immutable in use)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in custom_message_types().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store
