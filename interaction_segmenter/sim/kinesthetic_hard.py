"""Harder kinesthetic tasks: the plain tasks of `sim.kinesthetic` with what real
demonstrations bring and our plain simulator does not.

* the surfaces (grater, pad, plate) inclined 15-35 degrees about their own y and turned by
  any yaw: the object's z (its surface normal) is along no world axis;
* a different number of strokes per demonstration (grating 5 +- 1, wiping 4 +- 2), each stroke as
  long as before, so the contact lasts longer or shorter;
* demonstrations of different speed (every segment's duration times 1 +- 0.25);
* the contact height differs between demonstrations (vegetable or tool length, up to 5 cm) and
  sinks while grating (the vegetable is grated away, 1 cm);
* a pressing force of 10 +- 0.8 N along the surface normal while stroking along it;
* sensor bias, a drift of the force reading over the demonstration, stale F/T stretches.

The truth is the plain tasks' truth: per segment its reference frame, z (the surface normal) force
in contact segments, everything else position. ``hard_style(task)`` gives the style of
``grating_hard``, ``stations_hard`` or ``wiping_hard``; simulate it with
`sim.kinesthetic.simulate_kinesthetic`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from interaction_segmenter.sim.kinesthetic import KinestheticStyle, kinesthetic_style

HARD_TASKS = ("grating_hard", "stations_hard", "wiping_hard")

_COMMON: dict[str, Any] = {
    "stroke_spread": 1,
    "speed_spread": 0.25,
    "wrench_drift_n": 1.0,
    "wrench_bias_n": 1.0,
    "stale_per_s": 0.2,
}


def hard_style(task: str, **overrides: Any) -> KinestheticStyle:
    """The style of a hard task (its defaults), with overrides."""
    if task == "grating_hard":
        base = kinesthetic_style(
            "grating",
            object_tilt_rad=(np.radians(15.0), np.radians(35.0)),
            object_yaw_rad=np.pi,
            normal_force_n=10.0,
            normal_force_spread_n=0.8,
            height_spread_m=0.05,
            consume_m=0.01,
            tool_mass_kg=0.3,
            **_COMMON,
        )
    elif task == "stations_hard":
        base = kinesthetic_style(
            "stations",
            object_tilt_rad=(np.radians(15.0), np.radians(35.0)),
            object_yaw_rad=np.pi,
            normal_force_n=10.0,
            normal_force_spread_n=0.8,
            height_spread_m=0.05,
            tool_mass_kg=0.3,
            **{
                **_COMMON,
                "stroke_spread": 0,
            },  # one press of 2 strokes (a short press stays >= 1 s)
        )
    elif task == "wiping_hard":
        base = kinesthetic_style("wiping", **{**_COMMON, "stroke_spread": 2, "stale_per_s": 0.6})
    else:
        raise ValueError(f"unknown hard kinesthetic task {task!r}; known: {list(HARD_TASKS)}")
    return replace(base, **overrides)
