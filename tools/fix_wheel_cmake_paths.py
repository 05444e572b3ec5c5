"""Rewrite include paths of the wheel-build machine in the ROS wheels' CMake exports.

The ros-jazzy-* wheels were built under /opt/python/cp311-cp311; their exported CMake
targets name that interpreter's include directory and numpy's, which do not exist
here, and CMake then refuses to generate. This points them at this venv's
interpreter and numpy. Running it twice changes nothing.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_PREFIX = "/opt/python/cp311-cp311"


def replacements() -> dict[str, str]:
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    return {
        f"{BUILD_PREFIX}/lib/{version}/site-packages/numpy/_core/include": numpy.get_include(),
        f"{BUILD_PREFIX}/include/{version}": sysconfig.get_paths()["include"],
    }


def fix_tree(venv: Path) -> int:
    changed = 0
    subs = replacements()
    for path in [*venv.glob("share/*/cmake/*.cmake"), *venv.glob("lib/cmake/**/*.cmake")]:
        text = path.read_text(encoding="utf-8", errors="surrogateescape")
        new = text
        for old, value in subs.items():
            new = new.replace(old, value)
        if new != text:
            path.write_text(new, encoding="utf-8", errors="surrogateescape")
            changed += 1
    return changed


if __name__ == "__main__":
    count = fix_tree(Path(sys.argv[1]))
    print(f"fixed build-machine paths in {count} CMake files")
