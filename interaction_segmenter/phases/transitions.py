"""Phase transitions as events, at two speeds of truth (the live node's `phase_transitions`).

Per frame the tracker gives the online filtered states (hysteresis on p(x_t | y_1..t): no lag,
what a robot reacts to) and, one smoothing lag later, the decided states (what is recorded).
`TransitionDetector.update` turns their changes into events:

* a *provisional* event when a filtered state changes, dated to the current frame;
* a *confirmed* event when a decided state changes, dated to the decided frame (for an
  object-object start from the rigid-attachment detector: the back-dated start it reports).

Every confirmed event is preceded by a provisional one of the same pair and direction: when the
smoother decides a change the filter never showed (rare: the filter's probability stayed on one
side of the thresholds), the provisional event is emitted just before the confirmation, with
the same detection time. Detection latency = detection time - dated time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.types import BoolArray, FloatArray


@dataclass(frozen=True)
class Transition:
    pair: int  # index into the detector's pairs
    start: bool  # True: the phase starts; False: it ends
    confirmed: bool
    dated: float  # seconds: the frame the transition is dated to
    detected: float  # seconds: the frame at which it was detected

    @property
    def latency_s(self) -> float:
        return self.detected - self.dated


class TransitionDetector:
    """Events of `n_pairs` pairs from their filtered and decided states, frame by frame."""

    def __init__(self, n_pairs: int) -> None:
        self.filtered = np.zeros(n_pairs, dtype=bool)
        self.decided = np.zeros(n_pairs, dtype=bool)
        # Direction of the latest provisional event not yet confirmed: 1 start, 0 end, -1 none.
        self._open = np.full(n_pairs, -1, dtype=np.int8)

    def update(
        self,
        stamp: float,
        filtered: BoolArray,
        decided_stamp: float | None,
        decided: BoolArray | None,
        dated_starts: FloatArray | None = None,
    ) -> list[Transition]:
        """`dated_starts` (n_pairs,): where finite, the dated time of a confirmed start."""
        events: list[Transition] = []
        for p in np.flatnonzero(filtered != self.filtered):
            start = bool(filtered[p])
            events.append(Transition(int(p), start, False, stamp, stamp))
            self._open[p] = int(start)
        self.filtered = np.array(filtered, dtype=bool)
        if decided_stamp is None or decided is None:
            return events
        for p in np.flatnonzero(decided != self.decided):
            start = bool(decided[p])
            dated = decided_stamp
            if start and dated_starts is not None and np.isfinite(dated_starts[p]):
                dated = float(dated_starts[p])
            if self._open[p] != int(start):
                events.append(Transition(int(p), start, False, dated, stamp))
            events.append(Transition(int(p), start, True, dated, stamp))
            self._open[p] = -1
        self.decided = np.array(decided, dtype=bool)
        return events
