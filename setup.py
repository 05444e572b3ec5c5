"""ament_python package definition of interaction_segmenter."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "interaction_segmenter"


def tree_data_files(top: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under `top`, keeping sub-folders."""
    entries = []
    for folder in sorted({str(Path(f).parent) for f in glob(f"{top}/**/*", recursive=True)}):
        files = sorted(f for f in glob(f"{folder}/*") if Path(f).is_file())
        if files:
            entries.append((f"share/{PACKAGE}/{folder}", files))
    return entries


NODES = {
    # console script name -> module with a main()
    "interaction_node": "interaction_segmenter.phases.node",
    "controller_node": "interaction_segmenter.control.node",
    "action_node": "interaction_segmenter.actions.node",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
        *tree_data_files("bags"),
    ],
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "pyyaml",
        "rosbags",
        "matplotlib",
        "numba",  # the rigid-attachment recursion (phases/attachment_batch.py)
        'backports.zstd; python_version < "3.14"',  # results.mcap chunks (io/mcap_file.py)
    ],
    # `analyze --scheduler tcp://host:8786` runs the batch on a Dask cluster.
    extras_require={
        "cluster": ["distributed"],
        "import": ["c3d", "pympi-ling"],
        "foxglove": ["foxglove-sdk"],
    },
    zip_safe=True,
    maintainer="interaction_segmenter developers",
    maintainer_email="interaction-segmenter@example.com",
    description="Interaction phases, constraints, action segments and stiffness from demos.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "interaction-segmenter = interaction_segmenter.cli:main",
            *(f"{name} = {module}:main" for name, module in NODES.items()),
        ],
    },
)
