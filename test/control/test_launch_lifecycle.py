"""The launch file's lifecycle path for controller_node (launch / launch_ros are not installed
here: the file is run on recording stand-ins, as test/commands/test_run.py does for the rest).

What this verifies: with a controller file the launch file starts controller_node as a
LifecycleNode with its own autostart off (and the other nodes as plain Nodes), emits configure
at start, and registers activate on the configure transition's end (configuring -> inactive,
so a later deactivate does not re-activate it), with the transition ids of lifecycle_msgs and
the node matched by `matches_action`. The class and keyword names are those of launch_ros's
LifecycleNode, OnStateTransition and events.lifecycle.ChangeState; that launch_ros then
dispatches them is not run here. The transitions themselves (configure, activate, deactivate
-> safe stiffness) are tested on the real node over DDS in test_node_lifecycle.py."""

from __future__ import annotations

from pathlib import Path

import pytest
from lifecycle_msgs.msg import Transition
from support.run_cases import SCENE, load_launch_file

from interaction_segmenter.common import paths
from interaction_segmenter.control.node_settings import PARAMETERS


def test_the_launch_file_configures_then_activates_controller_node(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    launch_file = load_launch_file(monkeypatch, paths.share_dir())
    (tmp_path / "scene.yaml").write_text(SCENE)
    context = {
        "scene_file": str(tmp_path / "scene.yaml"),
        "params_file": "",
        "use_sim_time": "false",
        "bag": "",
        "rate": "1.0",
        "namespace": "lab",
        "log_level": "info",
        "remappings": "",
        "controller_file": str(tmp_path / "controller.json"),
    }
    actions = launch_file.launch_setup(context)
    lifecycle = [a for a in actions if a.kind == "LifecycleNode"]
    assert len(lifecycle) == 1
    node = lifecycle[0]
    assert node.kwargs["name"] == "controller_node" and node.kwargs["namespace"] == "lab"
    assert node.kwargs["executable"] == "controller_node"
    # its own autostart off (the launch drives it), after every other parameter source
    assert node.kwargs["parameters"][-1] == {"autostart": False}
    assert node.kwargs["parameters"][-2]["controller_file"] == context["controller_file"]
    assert "autostart" in {p.name for p in PARAMETERS}
    # the other nodes stay plain nodes
    assert all(a.kind == "Node" for a in actions[: actions.index(node)])
    # configure emitted at start, for this node
    emitted = [a for a in actions if a.kind == "EmitEvent"]
    assert len(emitted) == 1
    configure = emitted[0].kwargs["event"]
    assert configure.kind == "ChangeState"
    assert configure.kwargs["lifecycle_node_matcher"] == ("matches", node)
    assert configure.kwargs["transition_id"] == Transition.TRANSITION_CONFIGURE
    # activate once configure has ended in inactive, and only then
    (handler,) = [a for a in actions if a.kind == "RegisterEventHandler"]
    on = handler.args[0]
    assert on.kind == "OnStateTransition"
    assert on.kwargs["target_lifecycle_node"] is node
    assert (on.kwargs["start_state"], on.kwargs["goal_state"]) == ("configuring", "inactive")
    (activate,) = on.kwargs["entities"]
    assert activate.kind == "EmitEvent"
    event = activate.kwargs["event"]
    assert event.kwargs["lifecycle_node_matcher"] == ("matches", node)
    assert event.kwargs["transition_id"] == Transition.TRANSITION_ACTIVATE
    # configure comes after the handler is registered (the launch runs actions in order)
    assert actions.index(handler) < actions.index(emitted[0])
