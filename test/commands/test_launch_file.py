"""The launch file starts the nodes `run` starts, with the same configuration; package.xml
names every runtime dependency (no process is started)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from xml.etree import ElementTree

import pytest
from support.bags import write_bag
from support.ros_env import REPO
from support.run_cases import (
    SCENE,
    START_NS,
    load_launch_file,
    parse_run,
    wait_topics,
)

from interaction_segmenter.commands import run
from interaction_segmenter.common import paths


def test_launch_file_starts_the_suite_with_the_same_config_as_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    description = launch_file.generate_launch_description()
    declared = [a.args[0] for a in description.args[0] if a.args]
    assert declared[:5] == ["scene_file", "params_file", "use_sim_time", "bag", "rate"]
    assert declared[5:] == ["namespace", "log_level", "remappings", "controller_file"]

    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    params = tmp_path / "mine.yaml"
    params.write_text("{}\n")
    context = {
        "scene_file": "",
        "params_file": str(params),
        "use_sim_time": "auto",
        "bag": str(tmp_path / "bag"),
        "rate": "2.0",
        "namespace": "",
        "log_level": "info",
        "remappings": "",
        "controller_file": "",
    }
    node, replay = launch_file.launch_setup(context)
    expected, _replay = run.build_children(
        parse_run("--bag", str(tmp_path / "bag"), "--params-file", str(params))
    )
    assert node.kwargs["package"] == "interaction_segmenter"
    assert node.kwargs["name"] == expected.name == run.SUITE[0].name
    assert node.kwargs["executable"] == run.SUITE[0].executable
    # The same parameter sources in the same order as `run`'s command line.
    files = [p for p in node.kwargs["parameters"] if isinstance(p, str)]
    assert files == [
        expected.command[i + 1] for i, a in enumerate(expected.command) if a == "--params-file"
    ]
    overrides = node.kwargs["parameters"][-1]
    assert overrides == {"use_sim_time": True, "scene_file": str(tmp_path / "scene.yaml")}
    assert Path(replay.kwargs["cmd"][0]).name == "interaction-segmenter"
    assert replay.kwargs["cmd"][1:5] == [
        "replay",
        str(tmp_path / "bag"),
        "--rate",
        "2.0",
    ]
    wait_topics = replay.kwargs["cmd"][replay.kwargs["cmd"].index("--wait-topics") + 1 :]
    assert wait_topics == ["/mocap/cup/pose", "/mocap/plate/pose"]  # the scene's topics

    live = launch_file.launch_setup(dict(context, bag="", params_file=""))
    assert len(live) == len(run.SUITE)
    assert live[0].kwargs["parameters"][-1] == {"use_sim_time": False}


def test_launch_file_takes_namespace_remaps_log_level_and_the_install_scripts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    # A colcon install puts console scripts in <prefix>/lib/<package>, not on PATH.
    script = tmp_path / "lib" / "interaction_segmenter" / "interaction-segmenter"
    script.parent.mkdir(parents=True)
    script.write_text("#!/bin/sh\n")
    script.chmod(0o755)
    monkeypatch.setattr(
        sys.modules["ament_index_python.packages"],
        "get_package_prefix",
        lambda _pkg: str(tmp_path),
        raising=False,
    )
    assert launch_file.package_executable("interaction-segmenter") == str(script)
    (tmp_path / "scene.yaml").write_text(SCENE)
    context = {
        "scene_file": str(tmp_path / "scene.yaml"),
        "params_file": "",
        "use_sim_time": "false",
        "bag": "",
        "rate": "1.0",
        "namespace": "lab1",
        "log_level": "debug",
        "remappings": "/mocap/cup/pose:=/vrpn/cup/pose, /diagnostics:=/lab1/diagnostics",
        "controller_file": "",
    }
    (node,) = launch_file.launch_setup(context)
    assert node.kwargs["namespace"] == "lab1"
    assert node.kwargs["remappings"] == [
        ("/mocap/cup/pose", "/vrpn/cup/pose"),
        ("/diagnostics", "/lab1/diagnostics"),
    ]
    assert node.kwargs["arguments"] == ["--ros-args", "--log-level", "debug"]
    with pytest.raises(ValueError, match="not from:=to"):
        launch_file.launch_setup(dict(context, remappings="/a=/b"))


def test_package_xml_lists_every_runtime_dependency_the_code_imports() -> None:
    """Third-party modules imported by the package, mapped to their rosdep keys."""
    rosdep_key = {
        "numpy": "python3-numpy",
        "scipy": "python3-scipy",
        "yaml": "python3-yaml",
        "matplotlib": "python3-matplotlib",
        "tqdm": "python3-tqdm",
        "sklearn": "python3-sklearn",
    }
    # pip-installed, said in package.xml and the README; threadpoolctl has no rosdep key
    # (python3-sklearn depends on it); c3d, pympi (pympi-ling) and foxglove (foxglove-sdk)
    # are imported only by `import`, `labels` and the Foxglove bridge.
    no_rosdep_key = {"rosbags", "backports", "dtaidistance", "hmmlearn", "numba"}
    no_rosdep_key |= {"threadpoolctl", "c3d", "pympi", "foxglove"}
    # The standard library's zstd from Python 3.14 (io/mcap/; backports.zstd before).
    no_rosdep_key |= {"compression"}
    # Optional: imported only by `analyze --scheduler` (setup.py extra "cluster").
    no_rosdep_key |= {"distributed"}
    tree = ElementTree.parse(REPO / "package.xml")
    declared = {e.text for e in tree.getroot() if e.tag in ("exec_depend", "depend")}
    imported: set[str] = set()
    for source in (REPO / "interaction_segmenter").rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                imported |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module.split(".")[0])
    third_party = {
        name
        for name in imported - set(sys.stdlib_module_names) - {"interaction_segmenter"}
        if name not in no_rosdep_key
    }
    missing = sorted(name for name in third_party if rosdep_key.get(name, name) not in declared)
    assert missing == [], f"package.xml lacks exec_depend for: {missing}"


def test_launch_file_starts_the_nodes_run_starts_for_every_kind_of_scene(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Assembly, glove and kinesthetic scenes, with and without a controller file: the same
    node names, executables, parameter files and wait topics as `run`."""
    from support.kinesthetic_live import learned_setup

    launch_file = load_launch_file(monkeypatch, share=paths.share_dir())
    setup = learned_setup(tmp_path)
    bags = paths.bags_dir()
    cases = [
        (bags / "assembly_demo", None),
        (bags / "glove_s1", None),
        (bags / "kinesthetic_s1_demo0", None),
        (setup.held_out_bag, setup.controller_file),
    ]
    for bag, controller in cases:
        scene = setup.scene_file if controller else run.default_scene_for(bag)
        argv = ["--bag", str(bag), "--scene", str(scene)]
        if controller:
            argv += ["--controller", str(controller)]
        expected = run.build_children(parse_run(*argv))
        context = {
            "scene_file": str(scene),
            "params_file": "",
            "use_sim_time": "auto",
            "bag": str(bag),
            "rate": "1.0",
            "namespace": "",
            "log_level": "info",
            "remappings": "",
            "controller_file": str(controller or ""),
        }
        *actions, replay = launch_file.launch_setup(context)
        nodes = [a for a in actions if "executable" in a.kwargs]  # not the lifecycle events
        assert [n.kwargs["name"] for n in nodes] == [c.name for c in expected[:-1]], bag
        for node, child in zip(nodes, expected[:-1], strict=True):
            suite_node = next(
                n for n in (*run.SUITE, run.GLOVE_NODE, run.CONTROLLER_NODE) if n.name == child.name
            )
            assert node.kwargs["executable"] == suite_node.executable
            files = [p for p in node.kwargs["parameters"] if isinstance(p, str)]
            assert files == [
                child.command[i + 1] for i, a in enumerate(child.command) if a == "--params-file"
            ]
            # the dictionaries in order (controller_node's ends with autostart: false, the
            # launch drives its lifecycle)
            overrides = {
                k: v for p in node.kwargs["parameters"] if isinstance(p, dict) for k, v in p.items()
            }
            if child.name == "controller_node":
                assert overrides["controller_file"] == str(controller)
                assert overrides["autostart"] is False
                assert f"controller_file:={controller}" in child.command
        launch_wait = replay.kwargs["cmd"][replay.kwargs["cmd"].index("--wait-topics") + 1 :]
        assert launch_wait == wait_topics(expected), bag  # every one is in these bags
