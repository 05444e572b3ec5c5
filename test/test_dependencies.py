"""pyproject.toml is the one dependency list: the lock files, setup.py, package.xml and the
README's colcon line agree with it, and it names every third-party module the package imports.

The truth for "which distribution provides an imported module" is the venv's own metadata
(importlib.metadata.packages_distributions), not a table kept here.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path
from xml.etree import ElementTree

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
PROJECT = PYPROJECT["project"]
# rosdep keys of the runtime dependencies that have one on Ubuntu 24.04 (Jazzy); the others are
# installed with pip on a colcon install (the README's line).
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "pyyaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "scikit-learn": "python3-sklearn",
}


def names(requirements: list[str]) -> set[str]:
    return {canonicalize_name(Requirement(r).name) for r in requirements}


RUNTIME = names(PROJECT["dependencies"])
EXTRAS = {group: names(reqs) for group, reqs in PROJECT["optional-dependencies"].items()}


def pins(path: Path) -> dict[str, str]:
    found = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            requirement = Requirement(line)
            (spec,) = requirement.specifier
            assert spec.operator == "==", f"{path.name}: {line} is not pinned"
            found[canonicalize_name(requirement.name)] = spec.version
    return found


def imported_modules(top: Path) -> set[str]:
    modules: set[str] = set()
    for source in top.rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                modules.add(node.module.split(".")[0])
    # `compression` is the standard library's from Python 3.14 (backports.zstd before it).
    return modules - set(sys.stdlib_module_names) - {"interaction_segmenter", "compression"}


def test_requirements_pin_exactly_what_pyproject_lists_for_make_setup() -> None:
    locked = pins(REPO / "requirements.txt")
    wanted = RUNTIME | EXTRAS["cluster"] | EXTRAS["dev"] | EXTRAS["ros-wheels"]
    assert set(locked) == wanted, "run make lock"
    constraints = pins(REPO / "constraints.txt")
    differing = {n: (v, constraints.get(n)) for n, v in locked.items() if constraints.get(n) != v}
    assert differing == {}, "requirements.txt and constraints.txt disagree"


def test_setup_py_declares_no_second_list() -> None:
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    keywords = {k.arg for n in ast.walk(tree) if isinstance(n, ast.Call) for k in n.keywords}
    assert not keywords & {"install_requires", "extras_require", "entry_points", "name"}


def test_every_imported_third_party_module_is_a_declared_dependency() -> None:
    """A module of a PyPI distribution must come from the runtime list or the cluster extra;
    the rest (rclpy, the message packages) come from ROS and are package.xml's (test_run)."""
    providers = packages_distributions()
    ros_packages = {e.text for e in ElementTree.parse(REPO / "package.xml").getroot()}
    undeclared = {}
    for module in imported_modules(REPO / "interaction_segmenter"):
        dists = {canonicalize_name(d) for d in providers.get(module, [])}
        if module in ros_packages or any(d.startswith("ros-") for d in dists):
            continue  # a ROS package (or rosidl-generated messages): package.xml
        assert dists, f"{module} is imported but no installed distribution provides it"
        if not dists & (RUNTIME | EXTRAS["cluster"]):
            undeclared[module] = sorted(dists)
    assert undeclared == {}, "add these to pyproject.toml's dependencies"


def test_package_xml_and_the_readme_colcon_line_cover_every_runtime_dependency() -> None:
    tree = ElementTree.parse(REPO / "package.xml")
    declared = {e.text for e in tree.getroot() if e.tag in ("exec_depend", "depend")}
    readme = (REPO / "README.md").read_text(encoding="utf-8").replace("\\\n", " ")
    pip_installs = [
        line.split("#")[0].split(" install ", 1)[1]
        for line in readme.splitlines()
        if re.match(r"\s*(python3 -m )?pip3? install ", line)
    ]
    by_pip = {
        canonicalize_name(Requirement(word).name)
        for words in pip_installs
        for word in words.split()
        if not word.startswith("-")
    }
    missing = sorted(
        name for name in RUNTIME if ROSDEP_KEYS.get(name) not in declared and name not in by_pip
    )
    assert missing == [], "neither a rosdep key in package.xml nor on the README's pip line"
    assert not {k for k in declared if k and k.startswith("python3-")} - set(ROSDEP_KEYS.values())
