"""What the `run` tests share: a small scene, `parse_run` (the command line `run` parses), and
the launch file loaded with launch / launch_ros replaced by recording stand-ins (launch_ros is
not installed here: the launch file is parsed and run on those stand-ins)."""

from __future__ import annotations

import argparse
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from interaction_segmenter.commands import run
from support.ros_env import REPO

NS = 1_000_000_000
START_NS = 1_700_000_000 * NS
SCENE = 'rate_hz: 50\npose_topic: "/mocap/{body}/pose"\nobjects: [cup, plate]\n'
LAUNCH_FILE = REPO / "launch" / "interaction_segmenter.launch.py"


def parse_run(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    run.configure(parser)
    return parser.parse_args(argv)


class Recorded:
    """A stand-in for a launch class: keeps its arguments; `kind` names the class it stands for."""

    kind = ""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def recorder(kind: str) -> type:
    return type(kind, (Recorded,), {"kind": kind})


class LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: dict[str, str]) -> str:
        return context[self.name]


def load_launch_file(monkeypatch: pytest.MonkeyPatch, share: Path) -> types.ModuleType:
    """Import the launch file with launch / launch_ros replaced by recording stand-ins."""
    stubs = {
        "launch": {"LaunchContext": dict, "LaunchDescription": Recorded},
        "launch.actions": {
            name: recorder(name)
            for name in (
                "DeclareLaunchArgument",
                "ExecuteProcess",
                "OpaqueFunction",
                "EmitEvent",
                "RegisterEventHandler",
            )
        },
        "launch.events": {"matches_action": lambda action: ("matches", action)},
        "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {
            "Node": recorder("Node"),
            "LifecycleNode": recorder("LifecycleNode"),
        },
        # controller_node's lifecycle wiring (checked in test/control/test_launch_lifecycle.py)
        "launch_ros.event_handlers": {"OnStateTransition": recorder("OnStateTransition")},
        "launch_ros.events": {},
        "launch_ros.events.lifecycle": {"ChangeState": recorder("ChangeState")},
        "ament_index_python.packages": {"get_package_share_directory": lambda _pkg: str(share)},
    }
    for module_name, attributes in stubs.items():
        module = types.ModuleType(module_name)
        for attribute, value in attributes.items():
            setattr(module, attribute, value)
        monkeypatch.setitem(sys.modules, module_name, module)
    spec = importlib.util.spec_from_file_location("interaction_segmenter_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def wait_topics(children: list[run.ChildSpec]) -> list[str]:
    replay = children[-1]
    assert replay.is_replay
    return list(replay.command[replay.command.index("--wait-topics") + 1 :])
