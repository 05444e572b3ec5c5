"""The command lines `interaction-segmenter run` builds for its nodes and the replay, and its
option errors (no process is started)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from support.bags import write_bag
from support.run_cases import (
    SCENE,
    START_NS,
    parse_run,
)

from interaction_segmenter.commands import run
from interaction_segmenter.common import paths
from interaction_segmenter.common.errors import UserFacingError


def test_the_real_suite_runs_the_interaction_node_with_its_config_and_the_replay(
    tmp_path: Path,
) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose", "/other"], [START_NS])
    params = tmp_path / "mine.yaml"
    params.write_text("interaction_node:\n  ros__parameters:\n    vote_rule: any\n")
    children = run.build_children(
        parse_run("--bag", str(tmp_path / "bag"), "--rate", "0.5", "--params-file", str(params))
    )
    node, replay = children
    assert node.name == "interaction_node" and not node.is_replay
    assert node.command == (
        sys.executable,
        *("-m", "interaction_segmenter.phases.node", "--ros-args"),
        *("-r", "__node:=interaction_node"),
        *("--params-file", str(paths.config_path("interaction_node.yaml"))),
        *("--params-file", str(params)),
        *("-p", f"scene_file:={tmp_path / 'scene.yaml'}"),
        *("-p", "use_sim_time:=true"),
    )
    assert replay.is_replay
    assert replay.command == (
        sys.executable,
        *("-m", "interaction_segmenter.cli", "replay", str(tmp_path / "bag")),
        *("--rate", "0.5", "--wait-for-subscribers", repr(run.REPLAY_WAIT_S)),
        *("--wait-topics", "/mocap/cup/pose"),  # the scene's topics that the bag has
    )


def test_without_a_bag_the_nodes_run_on_wall_time_with_the_given_scene(tmp_path: Path) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    (node,) = run.build_children(parse_run("--scene", str(tmp_path / "scene.yaml")))
    assert node.command[-2:] == ("-p", f"scene_file:={tmp_path / 'scene.yaml'}")
    assert "use_sim_time:=true" not in node.command


def test_without_scene_or_bag_the_node_keeps_the_scene_of_its_parameter_file() -> None:
    (node,) = run.build_children(parse_run())
    assert node.command[-2:] == ("--params-file", str(paths.config_path("interaction_node.yaml")))


def test_loop_is_passed_on_to_the_replay(tmp_path: Path) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    _node, replay = run.build_children(parse_run("--bag", str(tmp_path / "bag"), "--loop"))
    assert replay.command[-1] == "--loop" and "--rate" in replay.command


@pytest.mark.parametrize(
    ("make", "argv", "message"),
    [
        ("bag", ["--bag", "{tmp}/bag"], "no scene file next to the bag"),
        ("bag+scene", ["--bag", "{tmp}/bag", "--scene", "{tmp}/nope.yaml"], "no such scene file"),
        (
            "scene",
            ["--scene", "{tmp}/scene.yaml", "--params-file", "{tmp}/x.yaml"],
            "no such parameter file",
        ),
        ("bag+scene", ["--bag", "{tmp}/missing"], "no such bag"),
        ("other-bag+scene", ["--bag", "{tmp}/bag"], "none of the scene's topics"),
        ("bag+scene", ["--bag", "{tmp}/bag", "--rate", "0"], "--rate must be > 0"),
    ],
)
def test_bad_run_options_are_clear_errors_before_anything_starts(
    tmp_path: Path, make: str, argv: list[str], message: str
) -> None:
    if "scene" in make:
        (tmp_path / "scene.yaml").write_text(SCENE)
    if make.startswith("bag"):
        write_bag(tmp_path / "bag", ["/mocap/cup/pose"], [START_NS])
    if make.startswith("other-bag"):
        write_bag(tmp_path / "bag", ["/elsewhere"], [START_NS])
    args = parse_run(*(a.format(tmp=tmp_path) for a in argv))
    with pytest.raises(UserFacingError, match=re.escape(message)):
        run.build_children(args)


@pytest.mark.parametrize(
    ("present", "found"),
    [
        (["demo.scene.yaml", "demo/scene.yaml", "scene.yaml"], "demo.scene.yaml"),
        (["demo/scene.yaml", "scene.yaml"], "demo/scene.yaml"),
        (["scene.yaml", "other.scene.yaml"], "scene.yaml"),
    ],
)
def test_the_scene_next_to_the_bag_is_found_in_order(
    tmp_path: Path, present: list[str], found: str
) -> None:
    write_bag(tmp_path / "demo", ["/mocap/cup/pose"], [START_NS])
    for name in present:
        (tmp_path / name).write_text(SCENE)
    assert run.default_scene_for(tmp_path / "demo") == tmp_path / found


@pytest.mark.parametrize("option", [["--rate", "2"], ["--loop"], ["--stop-after-replay"]])
def test_replay_options_without_a_bag_are_an_error(tmp_path: Path, option: list[str]) -> None:
    (tmp_path / "scene.yaml").write_text(SCENE)
    with pytest.raises(UserFacingError, match=f"{option[0]} only apply with --bag"):
        run.build_children(parse_run("--scene", str(tmp_path / "scene.yaml"), *option))
