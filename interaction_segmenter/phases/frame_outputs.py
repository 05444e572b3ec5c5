"""What the interaction node publishes for each frame, as serialized messages.

Kept out of the node so that a test can run exactly the node's per-frame logic in-process
on the messages the node should keep, and compare.

With fixed-lag smoothing the tracker decides the states of frame t - lag at frame t; they
are published then, with frame t - lag's index, stamp and observed flags (held here for
`lag` frames), so every message describes one frame.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from interaction_segmenter.common.frames import Frame
from interaction_segmenter.common.types import BoolArray
from interaction_segmenter.phases.messages import (
    PhaseArrayEncoder,
    hand_pair_specs,
    hand_pairs_observed,
    pair_specs,
)
from interaction_segmenter.phases.tracker import FrameResult, InteractionTracker


@dataclass
class PhaseMessages:
    """The two phase arrays of one decided frame (CDR bytes)."""

    frame_index: int
    pairs: bytes  # finger-object and object-object pairs
    hands: bytes  # hand-object pairs


class PhaseOutputs:
    def __init__(self, tracker: InteractionTracker) -> None:
        self.tracker = tracker
        self.pair_encoder = PhaseArrayEncoder(pair_specs(tracker.layout))
        self.hand_encoder = PhaseArrayEncoder(hand_pair_specs(tracker.layout))
        self.pending: deque[tuple[int, BoolArray]] = deque()  # frames awaiting a decision

    def after_update(self, frame: Frame, result: FrameResult) -> PhaseMessages | None:
        """Call after `tracker.update(frame)`; the messages of the frame decided now, if any."""
        self.pending.append((frame.index, np.array(self.tracker.features.last_pair_valid)))
        if result.decided_stamp is None:
            return None
        index, observed = self.pending.popleft()
        layout = self.tracker.layout
        return PhaseMessages(
            index,
            self.pair_encoder.encode(
                index, result.decided_stamp, result.states, result.decided_probabilities, observed
            ),
            self.hand_encoder.encode(
                index,
                result.decided_stamp,
                result.hand_states,
                result.hand_probabilities,
                hand_pairs_observed(layout, observed),
            ),
        )
