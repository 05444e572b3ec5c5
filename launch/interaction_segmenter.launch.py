"""Start the interaction_segmenter node suite on a full ROS 2 install (launch_ros).

    ros2 launch interaction_segmenter interaction_segmenter.launch.py \\
        [scene_file:=S.yaml] [params_file:=P.yaml] [use_sim_time:=true|false] [bag:=BAG] [rate:=R]
        [namespace:=NS] [log_level:=info|debug|warn|error] [remappings:=from:=to,from:=to]
        [controller_file:=controller.json]

The same nodes with the same config as `interaction-segmenter run` (`run.suite_for`: the
interaction node, the action node when the scene has a glove, the controller node with
`controller_file`, then the interaction node only if the scene has hands): each node gets its
shipped config/ file, then `params_file` (which overrides only what it sets), then `scene_file`
and `use_sim_time` when given. With
`bag`, the bag is replayed by `interaction-segmenter replay` once the nodes subscribe, the
scene defaults to the one next to the bag and use_sim_time to true.

controller_node is a lifecycle node: it is started as a launch_ros LifecycleNode with
``autostart: false`` and the launch file drives it, configure at start and activate once the
configure transition has ended in inactive (`controller_lifecycle`); deactivate / shutdown stay
with the integrator (``ros2 lifecycle set /controller_node deactivate``), and Ctrl-C of the
launch shuts the node down through its own shutdown transition (the safe stiffness first).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "interaction_segmenter"
REPLAY_WAIT_S = "30.0"


def scene_next_to(bag: str) -> str:
    """The scene by the bag, looked up as `interaction-segmenter run` does ("" when none)."""
    from interaction_segmenter.commands.run import default_scene_for
    from interaction_segmenter.common.errors import UserFacingError

    try:
        return str(default_scene_for(Path(bag)))
    except UserFacingError:
        return ""


def package_executable(name: str) -> str:
    """A console script of this package: from the install's lib/<package> folder (where colcon
    and `setup.cfg` put them; not on PATH), else from PATH (a venv install)."""
    try:
        from ament_index_python.packages import get_package_prefix

        candidate = os.path.join(get_package_prefix(PACKAGE), "lib", PACKAGE, name)
        if os.access(candidate, os.X_OK):
            return candidate
    except Exception:  # not an ament install: the venv's bin folder is on PATH
        pass
    return shutil.which(name) or name


def parse_remappings(text: str) -> list[tuple[str, str]]:
    """`from:=to,from2:=to2` as launch_ros wants them."""
    pairs = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        source, separator, target = item.partition(":=")
        if not separator or not source or not target:
            raise ValueError(f"remappings: {item!r} is not from:=to")
        pairs.append((source, target))
    return pairs


def controller_lifecycle(options: dict) -> list:
    """controller_node as a LifecycleNode driven by the launch: its own autostart off, configure
    emitted at start, activate when the configure transition (configuring -> inactive) ends. A
    later deactivate -> inactive does not re-activate it (the start state is configuring)."""
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.events import matches_action
    from launch_ros.actions import LifecycleNode
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition

    parameters = [*options["parameters"], {"autostart": False}]
    node = LifecycleNode(**dict(options, parameters=parameters))

    def change(transition: int) -> EmitEvent:
        return EmitEvent(
            event=ChangeState(lifecycle_node_matcher=matches_action(node), transition_id=transition)
        )

    activate = RegisterEventHandler(
        OnStateTransition(
            target_lifecycle_node=node,
            start_state="configuring",
            goal_state="inactive",
            entities=[change(Transition.TRANSITION_ACTIVATE)],
        )
    )
    return [node, activate, change(Transition.TRANSITION_CONFIGURE)]


def launch_setup(context: LaunchContext) -> list:
    config_dir = os.path.join(get_package_share_directory(PACKAGE), "config")
    scene_file = LaunchConfiguration("scene_file").perform(context)
    params_file = LaunchConfiguration("params_file").perform(context)
    use_sim_time = LaunchConfiguration("use_sim_time").perform(context)
    bag = LaunchConfiguration("bag").perform(context)
    rate = LaunchConfiguration("rate").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context)
    log_level = LaunchConfiguration("log_level").perform(context)
    remappings = parse_remappings(LaunchConfiguration("remappings").perform(context))
    controller_file = LaunchConfiguration("controller_file").perform(context)
    if bag and not scene_file:
        scene_file = scene_next_to(os.path.abspath(bag))
    if use_sim_time == "auto":
        use_sim_time = "true" if bag else "false"
    overrides: dict[str, object] = {"use_sim_time": use_sim_time == "true"}
    if scene_file:
        overrides["scene_file"] = os.path.abspath(scene_file)

    # The nodes `interaction-segmenter run` starts for this scene (one list for both).
    from interaction_segmenter.commands.run import CONTROLLER_NODE, scene_topics, suite_for
    from interaction_segmenter.io.scene import load_scene

    scene = load_scene(scene_file) if scene_file else None
    controller = os.path.abspath(controller_file) if controller_file else None
    if controller is not None and scene is None:
        raise ValueError("controller_file needs a scene (scene_file, or the one by the bag)")
    nodes = suite_for(scene, Path(controller) if controller else None)
    actions: list = []
    for node in nodes:
        parameters: list = [os.path.join(config_dir, str(node.config))]
        if params_file:
            parameters.append(os.path.abspath(params_file))
        parameters.append(
            dict(overrides, controller_file=controller) if node is CONTROLLER_NODE else overrides
        )
        options = dict(
            package=PACKAGE,
            executable=node.executable,
            name=node.name,
            namespace=namespace,
            parameters=parameters,
            remappings=remappings,
            arguments=["--ros-args", "--log-level", log_level],
            output="screen",
        )
        if node is CONTROLLER_NODE:
            actions.extend(controller_lifecycle(options))
        else:
            actions.append(Node(**options))
    if bag:
        replay = [package_executable("interaction-segmenter"), "replay", os.path.abspath(bag)]
        replay += ["--rate", rate]
        replay += ["--wait-for-subscribers", REPLAY_WAIT_S]
        if scene is not None:
            # Start playing once the nodes subscribe to their topics (as `run` does).
            topics = scene_topics(scene, nodes, Path(controller) if controller else None)
            replay += ["--wait-topics", *topics]
        actions.append(
            ExecuteProcess(
                cmd=replay,
                name="replay",
                output="screen",
            )
        )
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "scene_file", default_value="", description="scene YAML (default: params file)"
            ),
            DeclareLaunchArgument(
                "params_file",
                default_value="",
                description="parameter YAML applied after the shipped config/ files",
            ),
            DeclareLaunchArgument(
                "use_sim_time",
                default_value="auto",
                description="true / false; auto: true when a bag is replayed",
            ),
            DeclareLaunchArgument(
                "bag", default_value="", description="replay this bag (rosbag2 folder or .mcap)"
            ),
            DeclareLaunchArgument("rate", default_value="1.0", description="replay speed"),
            DeclareLaunchArgument(
                "namespace", default_value="", description="namespace of every node"
            ),
            DeclareLaunchArgument(
                "log_level", default_value="info", description="debug, info, warn or error"
            ),
            DeclareLaunchArgument(
                "remappings", default_value="", description="topic remappings: from:=to,..."
            ),
            DeclareLaunchArgument(
                "controller_file",
                default_value="",
                description="controller.json (learn-controller): also start controller_node",
            ),
            OpaqueFunction(function=launch_setup),
        ]
    )
