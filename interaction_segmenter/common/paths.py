"""Where the package's shipped files (config/, bags/, launch/) are.

Installed with colcon or pip, they live in the ament share directory; in an editable
install (make setup) the source tree is used, so edits take effect at once.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = "interaction_segmenter"
_SOURCE_ROOT = Path(__file__).resolve().parents[2]  # the source tree (editable install)


def share_dir() -> Path:
    """The folder holding config/, bags/ and launch/."""
    if (_SOURCE_ROOT / "config").is_dir() and (_SOURCE_ROOT / "package.xml").is_file():
        return _SOURCE_ROOT
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(PACKAGE))


def config_path(name: str) -> Path:
    return share_dir() / "config" / name


def bags_dir() -> Path:
    return share_dir() / "bags"
