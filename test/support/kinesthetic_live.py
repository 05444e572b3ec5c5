"""Shared pieces of the controller-node tests: a learned controller with a held-out
demonstration, and a stand-in for the FZI cartesian_compliance_controller."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import (
    ControllerModel,
    model_from_learned,
    save_controller,
)
from interaction_segmenter.control.node_settings import FZI_PARAMETERS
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


def learned_setup(root: Path, seed: int = 31, n_learn: int = 6) -> LearnedSetup:
    """Learn on the first `n_learn` demonstrations; the last one is held out (and written as
    a bag with its scene)."""
    sim = simulate_kinesthetic(seed, kinesthetic_style("grating", n_demonstrations=n_learn + 1))
    learned = learn([demo_input(d) for d in sim.demonstrations[:n_learn]])
    model = model_from_learned(learned, "demo0")
    controller_file = save_controller(model, root / "controller.json")
    scene_file = root / "scene.yaml"
    save_scene(sim.scene, scene_file)
    held = SimulatedKinesthetic(sim.seed, sim.style, sim.objects, sim.demonstrations[-1:])
    files = write_kinesthetic(held, root, "held_out")
    return LearnedSetup(
        sim, model, controller_file, scene_file, sim.demonstrations[-1], files[0].bag
    )


class StandInCompliance(Node):
    """Declares the FZI controller's stiffness parameters and records every value set
    (rclpy's set_parameters service applies the parameters of one request one at a time)."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        for parameter in FZI_PARAMETERS:
            self.declare_parameter(parameter, 0.0)
        self.history: list[tuple[float, str, float]] = []
        self.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, parameters: list[Any]) -> SetParametersResult:
        import time

        now = time.monotonic()
        self.history.extend((now, p.name, float(p.value)) for p in parameters)
        return SetParametersResult(successful=True)

    def requests(self, gap_s: float = 0.1) -> list[tuple[float, dict[str, float]]]:
        """The values set, grouped into requests (entries closer than `gap_s`: rclpy may call the
        parameter callback once per parameter, and a loaded machine spreads those; the bridge
        sends at most a few requests a second, so requests are much further apart)."""
        groups: list[tuple[float, dict[str, float]]] = []
        for t, name, value in self.history:
            if groups and t - groups[-1][0] < gap_s and name not in groups[-1][1]:
                groups[-1][1][name] = value
            else:
                groups.append((t, {name: value}))
        return groups
