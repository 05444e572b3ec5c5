"""The action node's inputs between the messages and the features: the same gates as offline.

`GloveInput` takes the decoded glove messages (stamp, joint names, angles) and pose samples
(body, stamp, position) in arrival order and feeds `FeatureStream`:

* the glove stamps pass a `StampGate` of their own and the pose stamps one shared by every body
  (as the bag reader gates them): one stamp a day ahead is dropped as an outlier instead of
  making every later sample look old; ten agreeing stamps far from the others are a time jump
  (a replay looping, a clock stepped back): glove jumps start the features afresh, pose jumps
  forget the buffered poses, and the held samples are used;
* the glove layout (joint names and count) passes a `LayoutGate`: the layout most messages of
  the first second have, a change confirmed by 30 messages in a row switches it (rows are summed,
  so offline zero-padding and a live sum agree).

Every sample not used is counted by cause in ``dropped``; ``handed`` counts the samples given
to the features and ``held`` the ones the gates hold back now, so that every sample offered is
one of the three (`counts`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from interaction_segmenter.actions.features import (
    DEFAULT_MAX_GAP_S,
    ActionFeatures,
    FeatureStream,
    concatenate,
)
from interaction_segmenter.common.layout_gate import LayoutGate
from interaction_segmenter.common.stamps import DEFAULT_MAX_STAMP_JUMP_S, StampGate

Layout = tuple[tuple[str, ...], int]
GloveSample = tuple[float, np.ndarray, Layout]
PoseSample = tuple[int, float, np.ndarray]


class GloveInput:
    def __init__(
        self,
        objects: Sequence[str],
        max_gap: float = DEFAULT_MAX_GAP_S,
        max_jump_s: float = DEFAULT_MAX_STAMP_JUMP_S,
    ) -> None:
        self.features = FeatureStream(objects, max_gap)
        self.max_jump_s = max_jump_s
        self.dropped: Counter[str] = Counter()
        self.handed: Counter[str] = Counter()  # "glove", "poses": given to the features
        self.glove_jumps = 0
        self.pose_jumps = 0
        self._glove_gate: StampGate[GloveSample] = StampGate(max_jump_s)
        self._pose_gate: StampGate[PoseSample] = StampGate(max_jump_s)
        self._layout: LayoutGate[GloveSample] = LayoutGate()

    @property
    def total_dropped(self) -> int:
        return sum(self.dropped.values()) + self.features.dropped

    @property
    def held(self) -> int:
        """Samples the stamp and layout gates hold back now (neither used nor dropped yet)."""
        return self._glove_gate.held + self._pose_gate.held + self._layout.held

    def counts(self) -> Counter[str]:
        """Every sample offered so far by what became of it: ``handed_glove`` and
        ``handed_poses`` (of which the features dropped ``dropped_out_of_order_or_invalid``),
        ``dropped_<cause>`` of the gates; with `held`, they add up to the samples offered."""
        counts = Counter({f"dropped_{cause}": n for cause, n in self.dropped.items()})
        counts["dropped_out_of_order_or_invalid"] = self.features.dropped
        counts["handed_glove"] = self.handed["glove"]
        counts["handed_poses"] = self.handed["poses"]
        return counts

    def push_glove(
        self, stamp: float, names: Sequence[str], angles: np.ndarray
    ) -> ActionFeatures | None:
        """Offer one glove message. After a time jump of the glove clock: the last frames of
        the stream before it (the caller segments them, then restarts what it built on the
        features, which start afresh); else None."""
        values = np.asarray(angles, dtype=float).ravel()
        if not (np.isfinite(stamp) and values.size and np.all(np.isfinite(values))):
            self.dropped["invalid"] += 1  # before the gates, as the bag reader does
            return None
        layout = (tuple(str(n) for n in names), values.size)
        verdict = self._glove_gate.offer(stamp, (stamp, values, layout))
        self.dropped["stamp_outlier"] += len(verdict.dropped)
        if verdict.kind == "hold":
            return None
        tail = None
        if verdict.kind == "jump":
            self.glove_jumps += 1
            tail = self.features.flush()
            self.features.reset()
        for sample in verdict.segment if tail is not None else [(stamp, values, layout)]:
            self._offer_layout(sample)
        return tail

    def _offer_layout(self, sample: GloveSample) -> None:
        decided = self._layout.offer(sample[0], sample[2], sample)
        self.dropped["layout"] += len(decided.dropped)
        for stamp, values, _ in decided.accepted:
            self.handed["glove"] += 1
            self.features.push_glove(stamp, values)

    def push_pose(self, body: int, stamp: float, position: np.ndarray) -> None:
        values = np.asarray(position, dtype=float)
        if not (np.isfinite(stamp) and np.all(np.isfinite(values))):
            self.dropped["invalid"] += 1
            return
        verdict = self._pose_gate.offer(stamp, (body, stamp, values))
        self.dropped["stamp_outlier"] += len(verdict.dropped)
        if verdict.kind == "accept":
            self.handed["poses"] += 1
            self.features.push_pose(body, stamp, values)
        elif verdict.kind == "jump":
            self.pose_jumps += 1
            self.features.reset_poses()
            for held_body, held_stamp, held_values in verdict.segment:
                self.handed["poses"] += 1
                self.features.push_pose(held_body, held_stamp, held_values)

    def pop_ready(self) -> ActionFeatures:
        return self.features.pop_ready()

    def flush(self) -> ActionFeatures:
        """End of a recording: held stamp outliers are dropped, an open layout vote is
        decided, and every waiting frame is emitted."""
        self.dropped["stamp_outlier"] += len(self._glove_gate.flush())
        end = self._layout.flush()
        self.dropped["layout"] += len(end.dropped)
        for stamp, values, _ in end.accepted:
            self.handed["glove"] += 1
            self.features.push_glove(stamp, values)
        return concatenate([self.features.pop_ready(), self.features.flush()])
