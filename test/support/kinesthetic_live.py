"""Shared pieces of the controller-node tests: a learned controller with a held-out
demonstration, and a stand-in for the FZI cartesian_compliance_controller."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import (
    ControllerModel,
    model_from_learned,
    save_controller,
)
from interaction_segmenter.control.node_settings import FZI_PARAMETERS
from interaction_segmenter.control.reaching import fit_reaching, reference_path
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.sim.bags import write_kinesthetic
from interaction_segmenter.sim.kinesthetic import (
    KinestheticDemonstration,
    SimulatedKinesthetic,
    kinesthetic_style,
    simulate_kinesthetic,
)
from support.kinesthetic_scoring import demo_input


@dataclass
class LearnedSetup:
    sim: SimulatedKinesthetic
    model: ControllerModel
    controller_file: Path
    scene_file: Path
    held_out: KinestheticDemonstration
    held_out_bag: Path


def learned_setup(
    root: Path, seed: int = 31, n_learn: int = 6, reaching: bool = True
) -> LearnedSetup:
    """Learn on the first `n_learn` demonstrations (with SEDS fields of the reaching segments,
    as learn-controller does, unless `reaching` is False); the last one is held out (and
    written as a bag with its scene)."""
    sim = simulate_kinesthetic(seed, kinesthetic_style("grating", n_demonstrations=n_learn + 1))
    learned = learn([demo_input(d) for d in sim.demonstrations[:n_learn]])
    fields = fit_reaching(learned) if reaching else None
    model = model_from_learned(learned, "demo0", sim.scene, fields, reference_path(learned))
    controller_file = save_controller(model, root / "controller.json")
    scene_file = root / "scene.yaml"
    save_scene(sim.scene, scene_file)
    held = SimulatedKinesthetic(sim.seed, sim.style, sim.objects, sim.demonstrations[-1:])
    files = write_kinesthetic(held, root, "held_out")
    return LearnedSetup(
        sim, model, controller_file, scene_file, sim.demonstrations[-1], files[0].bag
    )


class StandInCompliance(Node):
    """Declares the FZI controller's stiffness parameters (doubles, or integers with
    `integer=True`: a set of doubles is then refused) and records every accepted set: one
    entry per parameter callback, which is one per request for set_parameters_atomically. Like
    FZI's controller it reads `<its name>/target_wrench` and `<its name>/target_frame`, and
    records them."""

    def __init__(self, name: str, integer: bool = False, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.target_wrenches: list[WrenchStamped] = []
        self.target_frames: list[PoseStamped] = []
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(
            WrenchStamped, f"{name}/target_wrench", self.target_wrenches.append, reliable
        )
        self.create_subscription(
            PoseStamped, f"{name}/target_frame", self.target_frames.append, reliable
        )
        for parameter in FZI_PARAMETERS:
            self.declare_parameter(parameter, 0 if integer else 0.0)
        self.sets: list[tuple[float, dict[str, float]]] = []
        self.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, parameters: list[Any]) -> SetParametersResult:
        import time

        self.sets.append((time.monotonic(), {p.name: float(p.value) for p in parameters}))
        return SetParametersResult(successful=True)

    def requests(self) -> list[tuple[float, dict[str, float]]]:
        """The sets that carried stiffness values (not the declarations)."""
        return [(t, v) for t, v in self.sets if set(v) & set(FZI_PARAMETERS)]

    def current(self) -> dict[str, float]:
        return {p: float(self.get_parameter(p).value) for p in FZI_PARAMETERS}
