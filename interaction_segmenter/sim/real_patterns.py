"""An assembly style built to show the error patterns of a real recording (three hands,
magnetic tracker), on top of the `realistic` style of `sim.assembly`:

* a hand that rests on (not beside) a part after releasing it, still, for seconds;
* a hand holding a part for a while after it is joined to another (the placement is held);
* brief brushes of a part that another hand is carrying: a free hand comes within a few
  centimetres of the moving part and goes along with it for 0.3-0.8 s, loosely (it wobbles
  against the part, it does not hold it). Not a phase: the labels are those of the
  simulation without the brushes.

`simulate_real_patterns(seed)` gives a `SimulatedAssembly` like `simulate_assembly` (truth,
tracked samples, labels, actions with the brushes as action 'brush'). The first two patterns
are settings of the assembly simulator; the brushes are added to its ideal poses afterwards
and every body is then tracked again (same tracker style, its own random stream).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from interaction_segmenter.common.types import FloatArray, PoseTracks, Results
from interaction_segmenter.sim.assembly import (
    STYLES,
    AssemblyStyle,
    SimulatedAction,
    SimulatedAssembly,
    simulate_assembly,
)
from interaction_segmenter.sim.tracker import common_tracker_offset, track_body

REAL_PATTERNS: AssemblyStyle = dataclasses.replace(
    STYLES["realistic"],
    rest_after_release_probability=0.8,
    rest_offset_m=(0.0, 0.012),  # on the part, or nearly
    rest_after_release_s=(3.0, 20.0),
    hold_before_release_s=(0.8, 2.5),  # the joined part held on
    regrasp_probability=0.2,
)
BRUSHES = (1, 3)  # per demonstration, inclusive
BRUSH_S = (0.3, 0.8)  # along with the part
BRUSH_RAMP_S = 0.4  # the approach and the withdrawal
BRUSH_DISTANCE_M = (0.02, 0.035)  # the fingers from the part's origin
BRUSH_WOBBLE_M = 0.006  # loose: amplitude of the fingers' motion against the part
BRUSH_WOBBLE_HZ = 1.5
MOVING_M_S = 0.05  # the carried part moves at least this fast around the brush
FREE_MARGIN_S = 1.0  # the brushing hand has no phase this close to the brush


def simulate_real_patterns(seed: int, n_parts: int | None = None) -> SimulatedAssembly:
    """One demonstration of the REAL_PATTERNS style with brushes (deterministic per seed and
    n_parts, as `simulate_assembly`)."""
    sim = simulate_assembly(seed, REAL_PATTERNS, n_parts)
    rng = np.random.default_rng([seed, 20])  # its own stream: the assembly is unchanged
    positions = sim.truth.positions.copy()
    brushes = _add_brushes(rng, sim, positions)
    truth = dataclasses.replace(sim.truth, positions=positions)
    times = truth.times
    tracker = sim.style.tracker
    common = common_tracker_offset(rng, times, sim.style.rate_hz, tracker)
    samples = {
        body: track_body(
            rng,
            times,
            positions[index],
            truth.quaternions[index],
            sim.style.rate_hz,
            tracker,
            common,
        )
        for index, body in enumerate(truth.bodies)
    }
    actions = sorted([*sim.actions, *brushes], key=lambda action: action.start)
    return dataclasses.replace(sim, truth=truth, samples=samples, actions=actions)


def _hand_intervals(labels: Results, hand: str) -> list[tuple[float, float]]:
    return [iv for phase in labels.phases if phase.a == hand for iv in phase.intervals]


def _add_brushes(
    rng: np.random.Generator, sim: SimulatedAssembly, positions: FloatArray
) -> list[SimulatedAction]:
    """Brushes into the fingers' ideal positions (B, T, 3); the actions they add."""
    truth: PoseTracks = sim.truth
    times = truth.times
    rate = sim.style.rate_hz
    hands = sim.scene.hands
    carries = [
        (phase.a, phase.b, start, end)
        for phase in sim.labels.phases
        if phase.a in hands
        for start, end in phase.intervals
        if end - start > 2 * BRUSH_S[1]
    ]
    rng.shuffle(carries)
    wanted = int(rng.integers(BRUSHES[0], BRUSHES[1] + 1))
    added: list[SimulatedAction] = []
    busy: list[tuple[float, float]] = []
    for carrier, part, start, end in carries:
        if len(added) == wanted:
            break
        part_row = truth.bodies.index(part)
        duration = float(rng.uniform(*BRUSH_S))
        ramp = BRUSH_RAMP_S
        speed = np.linalg.norm(np.gradient(truth.positions[part_row], axis=0), axis=1) * rate
        middle = (times > start + duration) & (times < end - duration)
        if not middle.any():
            continue
        centre = float(times[np.flatnonzero(middle)[np.argmax(speed[middle])]])
        first, last = centre - duration / 2, centre + duration / 2
        around = (times >= first) & (times <= last)
        if speed[around].min() < MOVING_M_S:
            continue
        window = (first - ramp - FREE_MARGIN_S, last + ramp + FREE_MARGIN_S)
        free = [
            hand
            for hand in hands
            if hand != carrier
            and all(b < window[0] or a > window[1] for a, b in _hand_intervals(sim.labels, hand))
        ]
        if not free or any(a < window[1] and b > window[0] for a, b in busy):
            continue
        brusher = free[int(rng.integers(len(free)))]
        weight = _ramp_weights(times, first, last, ramp)
        touched = weight > 0
        for finger in hands[brusher]:
            row = truth.bodies.index(finger)
            direction = rng.normal(0.0, 1.0, 3)
            direction[2] = abs(direction[2])  # from above or the side
            direction /= np.linalg.norm(direction)
            offset = direction * rng.uniform(*BRUSH_DISTANCE_M)
            phase = rng.uniform(0, 2 * np.pi, 3)
            wobble = BRUSH_WOBBLE_M * np.sin(
                2 * np.pi * BRUSH_WOBBLE_HZ * times[touched, None] + phase
            )
            target = truth.positions[part_row, touched] + offset + wobble
            w = weight[touched, None]
            positions[row, touched] = (1 - w) * positions[row, touched] + w * target
        busy.append(window)
        added.append(SimulatedAction(brusher, "brush", part, first, last))
    return added


def _ramp_weights(times: FloatArray, first: float, last: float, ramp: float) -> FloatArray:
    """0 outside [first - ramp, last + ramp], 1 in [first, last], smoothstep between."""
    rise = np.clip((times - (first - ramp)) / ramp, 0.0, 1.0)
    fall = np.clip(((last + ramp) - times) / ramp, 0.0, 1.0)
    x = np.minimum(rise, fall)
    return np.asarray(x * x * (3 - 2 * x))
