"""A grating controller learned as learn-controller does (learn, SEDS reaches, reference path)
from simulated kinesthetic demonstrations: the closed-loop test and tools/closed_loop_table.py."""

from __future__ import annotations

from interaction_segmenter.control.learn import learn
from interaction_segmenter.control.model_file import ControllerModel, model_from_learned
from interaction_segmenter.control.reaching import fit_reaching, reference_path
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic
from support.kinesthetic_scoring import demo_input


def learned_grating_controller(seed: int, demos: int) -> tuple[ControllerModel, float]:
    """The controller and the demonstrations' pressing force (the style's, simulator truth)."""
    style = kinesthetic_style("grating", n_demonstrations=demos)
    sim = simulate_kinesthetic(seed, style)
    learned = learn([demo_input(d) for d in sim.demonstrations])
    model = model_from_learned(
        learned, "demo0", sim.scene, fit_reaching(learned, seed), reference_path(learned)
    )
    return model, style.normal_force_n
