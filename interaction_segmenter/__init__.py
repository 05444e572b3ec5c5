"""interaction_segmenter: interaction phases, constraints, action segments and stiffness.

Importing the package makes a venv built by `make setup` usable without sourcing any
ROS set-up script: the venv is an ament prefix (the wheels and the interface package
are installed into it), so it is put on AMENT_PREFIX_PATH when missing there.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__version__ = "0.1.0"


def _ensure_ament_prefix() -> None:
    prefix = Path(sys.prefix)
    if not (prefix / "share" / "ament_index").is_dir():
        return
    current = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if str(prefix) not in current:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), *current])


_ensure_ament_prefix()
