"""Simulated demonstrations with ground truth (pure numpy; deterministic per seed).

Three families (issue 3):

* assembly: ``simulate_assembly(seed, style=None, n_parts=None) -> SimulatedAssembly`` with
  ``scene`` (Scene), ``truth`` (PoseTracks: ideal poses at the nominal rate), ``samples``
  (dict body -> BodySamples: what the tracker delivered: asynchronous stamps, gaps,
  occlusions, smooth noise, quaternion sign flips), ``labels`` (Results: phases of hands,
  fingers (``a`` = finger name) and object pairs, constraints of every attached pair, assembly
  order) and ``actions`` (who did what when). ``STYLES`` holds named ``AssemblyStyle``
  presets ("default", "brisk", "hesitant") for train-on-one-style / test-on-another.
* kinesthetic: ``simulate_kinesthetic(seed, style=None) -> SimulatedKinesthetic``.
* glove: ``simulate_glove(seed, style=None) -> SimulatedGlove``.
"""

from interaction_segmenter.core.sim.assembly import (
    STYLES,
    AssemblyStyle,
    SimulatedAction,
    SimulatedAssembly,
    simulate_assembly,
)
from interaction_segmenter.core.sim.tracker import TrackerStyle, track_body

__all__ = [
    "STYLES",
    "AssemblyStyle",
    "SimulatedAction",
    "SimulatedAssembly",
    "TrackerStyle",
    "simulate_assembly",
    "track_body",
]
