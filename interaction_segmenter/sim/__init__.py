"""Simulated demonstrations with ground truth (pure numpy; deterministic per seed).

Shared room: data generation for tests, benchmarks and the shipped bags, not an algorithm.
Imports `common` and `io` only. Three families:

* assembly: ``simulate_assembly(seed, style=None, n_parts=None) -> SimulatedAssembly`` with
  ``scene`` (Scene), ``truth`` (PoseTracks: ideal poses at the nominal rate), ``samples``
  (dict body -> BodySamples: what the tracker delivered: asynchronous stamps, gaps,
  occlusions, smooth noise, quaternion sign flips), ``labels`` (Results: phases of hands,
  fingers (``a`` = finger name) and object pairs, constraints of every attached pair, assembly
  order) and ``actions`` (who did what when). ``STYLES`` holds named ``AssemblyStyle``
  presets ("default", "brisk", "hesitant") for train-on-one-style / test-on-another.
* kinesthetic: ``simulate_kinesthetic(seed, kinesthetic_style(task)) -> SimulatedKinesthetic``
  (tasks ``grating``, ``stations``, ``wiping``): ``scene`` and ``demonstrations`` (each: ideal
  ``times`` / ``ee_positions`` / ``force_world``, recorded ``samples`` and ``streams`` (wrench in
  the sensor frame, tactile), ``segments`` with reference frame and per-axis variable of
  interest, ``truth_dict()``).
* glove: ``simulate_glove(seed, style=None) -> SimulatedGlove``: ``scene``, ``truth``,
  ``samples``, ``streams`` (22 joint angles), ``frame_labels`` (per glove frame: "" or the
  held object), ``phases``, ``truth_dict()``.

Ground-truth JSON formats are documented in each family's module; `sim.bags` writes their
bags, scenes and ground truth (`write_assembly`, `write_kinesthetic`, `write_glove`);
`interaction-segmenter simulate` is the command line.
"""

from interaction_segmenter.sim.assembly import (
    STYLES,
    AssemblyStyle,
    SimulatedAction,
    SimulatedAssembly,
    simulate_assembly,
)
from interaction_segmenter.sim.glove import GloveStyle, SimulatedGlove, simulate_glove
from interaction_segmenter.sim.kinesthetic import (
    KinestheticStyle,
    SimulatedKinesthetic,
    kinesthetic_style,
    simulate_kinesthetic,
)
from interaction_segmenter.sim.tracker import TrackerStyle, track_body

__all__ = [
    "STYLES",
    "AssemblyStyle",
    "GloveStyle",
    "KinestheticStyle",
    "SimulatedAction",
    "SimulatedAssembly",
    "SimulatedGlove",
    "SimulatedKinesthetic",
    "TrackerStyle",
    "kinesthetic_style",
    "simulate_assembly",
    "simulate_glove",
    "simulate_kinesthetic",
    "track_body",
]
