"""ament_python package definition of interaction_segmenter.

Name, version, dependencies and console scripts are in pyproject.toml (the one list); this
file adds the data files that ament_python installs under share/.
"""

from glob import glob
from pathlib import Path

from setuptools import setup

PACKAGE = "interaction_segmenter"


def tree_data_files(top: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under `top`, keeping sub-folders."""
    entries = []
    for folder in sorted({str(Path(f).parent) for f in glob(f"{top}/**/*", recursive=True)}):
        files = sorted(f for f in glob(f"{folder}/*") if Path(f).is_file())
        if files:
            entries.append((f"share/{PACKAGE}/{folder}", files))
    return entries


setup(
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        *tree_data_files("bags"),
    ],
    zip_safe=True,
)
