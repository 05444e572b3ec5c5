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

from interaction_segmenter.common.frame_stream import Frame
from interaction_segmenter.common.types import BoolArray
from interaction_segmenter.phases.constraint_messages import transition_bytes
from interaction_segmenter.phases.messages import (
    PhaseArrayEncoder,
    hand_pair_specs,
    hand_pairs_observed,
    pair_specs,
)
from interaction_segmenter.phases.tracker import FrameResult, InteractionTracker
from interaction_segmenter.phases.transitions import TransitionDetector


@dataclass
class PhaseMessages:
    """The two phase arrays of one decided frame (CDR bytes)."""

    frame_index: int
    pairs: bytes  # finger-object and object-object pairs
    hands: bytes  # hand-object pairs


class PhaseOutputs:
    def __init__(self, tracker: InteractionTracker) -> None:
        self.tracker = tracker
        self.pair_specs = pair_specs(tracker.layout)
        self.hand_specs = hand_pair_specs(tracker.layout)
        self.pair_encoder = PhaseArrayEncoder(self.pair_specs)
        self.hand_encoder = PhaseArrayEncoder(self.hand_specs)
        self.pending: deque[tuple[int, BoolArray]] = deque()  # frames awaiting a decision
        self.transitions = TransitionDetector(len(self.pair_specs) + len(self.hand_specs))

    def filtered(self, frame: Frame, result: FrameResult) -> PhaseMessages:
        """The online (no-lag) states of this very frame: what a robot reacts to."""
        observed = np.array(self.tracker.features.last_pair_valid)
        layout = self.tracker.layout
        return PhaseMessages(
            frame.index,
            self.pair_encoder.encode(
                frame.index, result.stamp, result.filtered_states, result.probabilities, observed
            ),
            self.hand_encoder.encode(
                frame.index,
                result.stamp,
                result.filtered_hand_states,
                layout.hand_probabilities(result.probabilities),
                hand_pairs_observed(layout, observed),
            ),
        )

    def transition_messages(self, result: FrameResult) -> list[bytes]:
        """`PhaseTransition` events of this frame: provisional (filtered) and confirmed."""
        n_pairs = len(self.pair_specs)
        decided = None
        if result.decided_stamp is not None:
            decided = np.concatenate([result.states, result.hand_states])
        events = self.transitions.update(
            result.stamp,
            np.concatenate([result.filtered_states, result.filtered_hand_states]),
            result.decided_stamp,
            decided,
            np.concatenate([result.dated_starts, np.full(len(self.hand_specs), np.nan)]),
        )
        messages = []
        for event in events:
            spec = (
                self.pair_specs[event.pair]
                if event.pair < n_pairs
                else self.hand_specs[event.pair - n_pairs]
            )
            messages.append(
                transition_bytes(
                    spec.kind,
                    spec.a,
                    spec.b,
                    event.start,
                    event.confirmed,
                    event.dated,
                    event.detected,
                )
            )
        return messages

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
