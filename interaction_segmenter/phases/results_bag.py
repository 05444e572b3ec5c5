"""results.mcap: one MCAP file with what a run saw and found, for Foxglove and for replay.

One regular file (not a rosbag2 folder; written by `io.mcap.writer`), readable by
Foxglove, rosbags, `ros2 bag play` and `interaction-segmenter replay`. Every message is stamped
and logged at its frame time, on the time origin of the input bag (the frame clock runs on the
poses' header stamps, or on the receive times with ``stamp_source: receive``). Topics:

* the input poses as the analysis used them, on the topics they were read from: one
  ``geometry_msgs/PoseStamped`` per body and frame on its pose topic (the scene's
  ``pose_type`` when it names another: TransformStamped, or Pose; a scene with
  ``tf_topic``: the /tf transforms below, also on that topic when it is not /tf). These are the
  frame-clock poses (the nearest sample within half a frame, or interpolated across a gap of
  at most ``max_gap``), so a body missing from a frame has no message there;
* ``/tf`` (``tf2_msgs/TFMessage``): per frame, world -> body for every body seen in it;
* ``/body_markers``, ``/interaction_markers``, ``/constraint_markers``
  (``visualization_msgs/MarkerArray``): bodies (first frame, then every
  `BODY_MARKER_PERIOD_S`, so that a viewer joining late or jumping in time gets them), lines
  of the active pairs (every frame a pair is active; a DELETE when it ends), constraints (at
  every constraint update); see `phases.visualization`;
* the interaction node's outputs: ``/interaction_phases``, ``/hand_phases``
  (``InteractionPhaseArray`` per frame), ``/constraints`` (``ConstraintArray`` at the frames
  the node would publish it);
* ``/tf_static`` (``tf2_msgs/TFMessage``): at each constraint update, every current constraint
  as parent -> ``PARENT/constraint/CHILD``.

/constraints, /tf_static and /constraint_markers are recorded as transient-local (latched), as
the node publishes them, so a replay latches them too.

Speed: the fixed-layout messages (poses, tf, markers of one set of active pairs, phase arrays)
are encoded in numpy batches of `CHUNK_FRAMES` frames and laid out as MCAP records in numpy too
(`io.mcap.writer`: a per-message writer would cost more than all the rest; docs/foxglove.md).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.forked import Beside, can_fork
from interaction_segmenter.common.stamps import seconds_to_nanoseconds, seconds_to_stamp
from interaction_segmenter.common.types import BoolArray, FloatArray, PoseTracks, Scene
from interaction_segmenter.io.cdr_template import FixedLayout
from interaction_segmenter.io.mcap.writer import McapFile, McapPart, MessageBatch
from interaction_segmenter.io.outputs import atomic_path
from interaction_segmenter.phases.analysis import PhaseTrace
from interaction_segmenter.phases.constraint_messages import CONSTRAINT_ARRAY_TYPE
from interaction_segmenter.phases.constraint_timeline import ConstraintUpdate
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.messages import (
    PHASE_ARRAY_TYPE,
    PhaseArrayEncoder,
    hand_pair_specs,
    pair_specs,
)
from interaction_segmenter.phases.model import PAIR_KINDS
from interaction_segmenter.phases.visualization import (
    DEFAULT_WORLD_FRAME,
    MARKER_ARRAY,
    TF_MESSAGE,
    PairMarker,
    body_marker_layout,
    constraint_marker_bytes,
    constraint_tf_bytes,
    input_pose_layout,
    pair_marker_layout,
    tf_layout,
)

PHASES_TOPIC = "/interaction_phases"
HAND_PHASES_TOPIC = "/hand_phases"
CONSTRAINTS_TOPIC = "/constraints"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
BODY_MARKERS_TOPIC = "/body_markers"
PAIR_MARKERS_TOPIC = "/interaction_markers"
CONSTRAINT_MARKERS_TOPIC = "/constraint_markers"
BODY_MARKER_PERIOD_S = 1.0
CHUNK_FRAMES = 2048  # frames encoded per numpy batch: bounds memory on long recordings


@dataclass(frozen=True)
class ResultsContent:
    """What goes into the file: the poses on the frame clock and the analysis of them."""

    scene: Scene
    tracks: PoseTracks
    frame_indices: NDArray[np.int64]  # (T,)
    trace: PhaseTrace
    layout: PairLayout
    pair_observed: BoolArray  # (P, T)
    hand_observed: BoolArray  # (H, T)
    constraint_messages: Sequence[tuple[float, bytes]]  # (stamp, ConstraintArray CDR)
    frame_id: str = DEFAULT_WORLD_FRAME  # the input poses' frame

    @property
    def world_frame(self) -> str:
        return self.frame_id or DEFAULT_WORLD_FRAME


def input_pose_topics(scene: Scene, bodies: Sequence[str]) -> dict[str, str]:
    """Topic -> type of the input poses as written (see the module docstring)."""
    if scene.tf_topic:
        return {scene.tf_topic: TF_MESSAGE}
    return {scene.topic_of(body): scene.pose_msgtype for body in bodies}


def results_topics(scene: Scene, bodies: Sequence[str] | None = None) -> dict[str, str]:
    """Every topic of a results file of `scene` -> its message type."""
    names = scene.tracked_bodies if bodies is None else bodies
    return {
        **input_pose_topics(scene, names),
        TF_TOPIC: TF_MESSAGE,
        TF_STATIC_TOPIC: TF_MESSAGE,
        BODY_MARKERS_TOPIC: MARKER_ARRAY,
        PAIR_MARKERS_TOPIC: MARKER_ARRAY,
        CONSTRAINT_MARKERS_TOPIC: MARKER_ARRAY,
        PHASES_TOPIC: PHASE_ARRAY_TYPE,
        HAND_PHASES_TOPIC: PHASE_ARRAY_TYPE,
        CONSTRAINTS_TOPIC: CONSTRAINT_ARRAY_TYPE,
    }


def write_results_file(
    path: Path,
    content: ResultsContent,
    progress: Callable[[int], None] | None = None,
    *,
    compress: bool = True,
) -> None:
    """Write the file (an existing `path` is an error); `progress(frames)` after each batch.
    Never half-written: built under a temporary name beside `path`, renamed when complete."""
    _check_target(path, content)
    with atomic_path(path) as temporary, McapFile(temporary, compress=compress) as out:
        _Writer(out, content).write(progress)


def _check_target(path: Path, content: ResultsContent) -> None:
    """No file is overwritten, and every constraint update has its message."""
    if len(content.constraint_messages) != len(content.trace.constraint_updates):
        raise ValueError("one ConstraintArray per constraint update expected")
    if Path(path).exists():
        raise FileExistsError(f"{path}: exists already (not overwriting)")


def write_results_file_beside(
    path: Path,
    content: ResultsContent,
    meanwhile: Callable[[], None],
    *,
    child_share: float = 0.5,
    compress: bool = True,
) -> None:
    """`write_results_file` by two processes, byte for byte the same file: a forked child
    writes the last `child_share` of the frame batches as a part (`io.mcap.writer.McapPart`)
    while this process runs `meanwhile()` (the other outputs) and then the first batches, and
    appends the part. Where nothing can be forked: `meanwhile()`, then the file in one go."""
    _check_target(path, content)
    batches = len(list(_chunks(len(content.tracks.times))))
    split = min(max(round(batches * (1.0 - child_share)), 1), batches)
    if split == batches or not can_fork():
        meanwhile()
        write_results_file(path, content, compress=compress)
        return
    with atomic_path(path) as temporary:
        part_path = temporary.with_name(temporary.name + ".part")

        def later_batches() -> McapPart:
            with McapFile(part_path, compress=compress, part=True) as part:
                _Writer(part, content).write(None, split)
                return part.close_part()

        try:
            with Beside(later_batches) as child:
                meanwhile()
                with McapFile(temporary, compress=compress) as out:
                    _Writer(out, content).write(None, 0, split)
                    out.append(child.result())
        finally:
            part_path.unlink(missing_ok=True)


class _Writer:
    """Encodes the messages batch by batch and writes them in frame order."""

    def __init__(self, out: McapFile, content: ResultsContent) -> None:
        self.out = out
        self.content = content
        tracks, trace, scene = content.tracks, content.trace, content.scene
        self.bodies = tracks.bodies
        world = content.world_frame
        # --- channels, and the rank of each topic within a frame (the order they are written)
        add = out.add_channel
        self.pose_channels: list[int] = []
        self.pose_layouts: list[FixedLayout] = []
        self.extra_tf_channel: int | None = None
        if scene.tf_topic:
            if scene.tf_topic != TF_TOPIC:
                self.extra_tf_channel = add(scene.tf_topic, TF_MESSAGE)
        else:
            msgtype = scene.pose_msgtype
            self.pose_channels = [add(scene.topic_of(body), msgtype) for body in self.bodies]
            self.pose_layouts = [input_pose_layout(msgtype, world, body) for body in self.bodies]
        self.tf_channel = add(TF_TOPIC, TF_MESSAGE)
        self.tf_static_channel = add(TF_STATIC_TOPIC, TF_MESSAGE, latched=True)
        self.body_marker_channel = add(BODY_MARKERS_TOPIC, MARKER_ARRAY)
        self.pair_marker_channel = add(PAIR_MARKERS_TOPIC, MARKER_ARRAY)
        self.constraint_marker_channel = add(CONSTRAINT_MARKERS_TOPIC, MARKER_ARRAY, latched=True)
        self.phase_channel = add(PHASES_TOPIC, PHASE_ARRAY_TYPE)
        self.hand_channel = add(HAND_PHASES_TOPIC, PHASE_ARRAY_TYPE)
        self.constraint_channel = add(CONSTRAINTS_TOPIC, CONSTRAINT_ARRAY_TYPE, latched=True)
        # --- encoders
        self.tf_layouts: dict[bytes, tuple[FixedLayout, NDArray[np.intp]]] = {}
        self.pair_layouts: dict[bytes, FixedLayout] = {}
        self.phase_encoder = PhaseArrayEncoder(pair_specs(content.layout))
        self.hand_encoder = PhaseArrayEncoder(hand_pair_specs(content.layout))
        self.body_layout = body_marker_layout(scene, self.bodies)
        self.times = tracks.times
        self.log_ns = seconds_to_nanoseconds(tracks.times)
        self.sec, self.nanosec = seconds_to_stamp(tracks.times)
        # --- pair markers: a line between two anchors (a body, or a hand's finger centroid)
        anchors = [
            _held_positions(tracks.positions[b], tracks.valid[b]) for b in range(len(self.bodies))
        ]
        body_index = {body: i for i, body in enumerate(self.bodies)}
        hand_anchor = {}
        for hand, fingers in scene.hands.items():
            hand_anchor[hand] = len(anchors)
            anchors.append(np.mean([anchors[body_index[f]] for f in fingers], axis=0))
        self.anchors = np.stack(anchors)  # (A, T, 3)
        self.markers: list[PairMarker] = []
        ends = []
        counts: dict[str, int] = {}
        kinds = [PAIR_KINDS[int(k)] for k in content.layout.kind]
        for (a, b), kind in zip(trace.pairs, kinds, strict=True):
            self.markers.append(PairMarker(kind, counts.setdefault(kind, 0)))
            counts[kind] += 1
            ends.append((body_index[a], body_index[b]))
        for h, (hand, obj) in enumerate(trace.hand_pairs):
            self.markers.append(PairMarker("hand_object", h))
            ends.append((hand_anchor[hand], body_index[obj]))
        self.marker_ends = np.asarray(ends, dtype=np.intp).reshape(-1, 2)
        self.states = np.concatenate([trace.states, trace.hand_states]).astype(bool)
        # --- bodies: at the first frame, then every BODY_MARKER_PERIOD_S
        period = np.floor((self.times - self.times[0]) / BODY_MARKER_PERIOD_S)
        self.body_marker_frames = np.flatnonzero(np.diff(period, prepend=-1.0) > 0)

    # --- encoding ----------------------------------------------------------------------

    def _tf_groups(self, chunk: slice) -> Iterator[tuple[NDArray[np.intp], NDArray[np.uint8]]]:
        """(frames, TFMessage rows) per set of bodies seen; frames without a body get none."""
        tracks = self.content.tracks
        for pattern, frames in _groups(tracks.valid[:, chunk].T):
            if not pattern.any():
                continue
            key = pattern.tobytes()
            if key not in self.tf_layouts:
                seen = np.flatnonzero(pattern)
                names = [self.bodies[b] for b in seen]
                self.tf_layouts[key] = (tf_layout(self.content.world_frame, names), seen)
            layout, seen = self.tf_layouts[key]
            at = frames + chunk.start
            translation = tracks.positions[np.ix_(seen, at)].transpose(1, 0, 2)
            rotation = tracks.quaternions[np.ix_(seen, at)].transpose(1, 0, 2)
            rows = layout.encode(
                {
                    "sec": self.sec[at],
                    "nanosec": self.nanosec[at],
                    "translation": translation.reshape(len(at), -1),
                    "rotation": rotation.reshape(len(at), -1),
                }
            )
            yield at, rows

    def _pair_marker_groups(
        self, chunk: slice
    ) -> Iterator[tuple[NDArray[np.intp], NDArray[np.uint8]]]:
        """(frames, MarkerArray rows) per set of active / just ended pairs (none: no row)."""
        states = self.states[:, chunk]
        before = (
            self.states[:, chunk.start - 1]
            if chunk.start > 0
            else np.zeros(len(self.states), dtype=bool)
        )
        previous = np.concatenate([before[:, None], states[:, :-1]], axis=1)
        keys = np.concatenate([states, previous & ~states]).T  # (F, 2M): added | deleted
        n = len(self.markers)
        for pattern, frames in _groups(keys):
            if not pattern.any():
                continue
            added, deleted = np.flatnonzero(pattern[:n]), np.flatnonzero(pattern[n:])
            key = pattern.tobytes()
            if key not in self.pair_layouts:
                self.pair_layouts[key] = pair_marker_layout(
                    self.content.world_frame,
                    [self.markers[m] for m in added],
                    [self.markers[m] for m in deleted],
                )
            at = frames + chunk.start
            ends = self.marker_ends[added]  # (n_added, 2) anchor indices
            points = self.anchors[:, at][ends]  # (n_added, 2, F, 3)
            rows = self.pair_layouts[key].encode(
                {
                    "sec": self.sec[at],
                    "nanosec": self.nanosec[at],
                    "points": points.transpose(2, 0, 1, 3).reshape(len(at), -1),
                }
            )
            yield at, rows

    # --- writing -----------------------------------------------------------------------

    def write(
        self,
        progress: Callable[[int], None] | None,
        first_batch: int = 0,
        stop_batch: int | None = None,
    ) -> None:
        """Per batch of frames (batches first_batch to stop_batch), every topic's rows,
        ordered within a frame by topic rank."""
        content = self.content
        trace, tracks = content.trace, content.tracks
        updates = sorted(
            zip(trace.constraint_updates, content.constraint_messages, strict=True),
            key=lambda item: item[0].stamp,
        )
        batches = list(_chunks(len(self.times)))[first_batch:stop_batch]
        next_update = 0
        if batches and batches[0].start > 0:  # those the batches before this one carried
            before = self.times[batches[0].start - 1]
            while next_update < len(updates) and updates[next_update][0].stamp <= before:
                next_update += 1
        body_rows = self.body_layout.encode(
            {
                "sec": self.sec[self.body_marker_frames],
                "nanosec": self.nanosec[self.body_marker_frames],
            }
        )
        for chunk in batches:
            batch = MessageBatch()
            log_ns = self.log_ns[chunk]
            for b, channel in enumerate(self.pose_channels):
                rows = self.pose_layouts[b].encode(
                    {
                        "sec": self.sec[chunk],
                        "nanosec": self.nanosec[chunk],
                        "position": tracks.positions[b, chunk],
                        "orientation": tracks.quaternions[b, chunk],
                    }
                )
                seen = tracks.valid[b, chunk]
                batch.add(channel, log_ns[seen], rows[seen], rank=0)
            for at, rows in self._tf_groups(chunk):
                batch.add(self.tf_channel, self.log_ns[at], rows, rank=1)
                if self.extra_tf_channel is not None:
                    batch.add(self.extra_tf_channel, self.log_ns[at], rows, rank=1)
            due = (self.body_marker_frames >= chunk.start) & (self.body_marker_frames < chunk.stop)
            batch.add(
                self.body_marker_channel,
                self.log_ns[self.body_marker_frames[due]],
                body_rows[due],
                rank=2,
            )
            for at, rows in self._pair_marker_groups(chunk):
                batch.add(self.pair_marker_channel, self.log_ns[at], rows, rank=3)
            phase_rows = self.phase_encoder.encode_many(
                content.frame_indices[chunk],
                self.times[chunk],
                trace.states[:, chunk].T,
                trace.probabilities[:, chunk].T,
                content.pair_observed[:, chunk].T,
            )
            batch.add(self.phase_channel, log_ns, phase_rows, rank=4)
            hand_rows = self.hand_encoder.encode_many(
                content.frame_indices[chunk],
                self.times[chunk],
                trace.hand_states[:, chunk].T,
                trace.hand_probabilities[:, chunk].T,
                content.hand_observed[:, chunk].T,
            )
            batch.add(self.hand_channel, log_ns, hand_rows, rank=5)
            # Constraint updates up to this batch's last frame (those after the last frame at
            # the end), at their own stamps.
            last = chunk.stop == len(self.times)
            while next_update < len(updates) and (
                last or updates[next_update][0].stamp <= self.times[chunk.stop - 1]
            ):
                self._add_update(batch, *updates[next_update])
                next_update += 1
            self.out.write(batch)
            if progress is not None:
                progress(chunk.stop - chunk.start)

    def _add_update(
        self, batch: MessageBatch, update: ConstraintUpdate, message: tuple[float, bytes]
    ) -> None:
        stamp, data = message
        estimates = update.estimates
        t = int(seconds_to_nanoseconds(stamp))
        batch.add_bytes(self.constraint_channel, t, data, rank=6)
        batch.add_bytes(self.tf_static_channel, t, constraint_tf_bytes(estimates, stamp), rank=7)
        batch.add_bytes(
            self.constraint_marker_channel, t, constraint_marker_bytes(estimates, stamp), rank=8
        )


def _chunks(n: int) -> Iterator[slice]:
    for start in range(0, n, CHUNK_FRAMES):
        yield slice(start, min(start + CHUNK_FRAMES, n))


def _groups(rows: NDArray[np.bool_]) -> Iterator[tuple[NDArray[np.bool_], NDArray[np.intp]]]:
    """Distinct rows of a (F, K) boolean matrix with the positions of the rows equal to each.

    The rows change rarely (at phase transitions, or when a body drops out), so equal rows come
    in runs: the runs are found with one comparison of neighbours and merged by their bytes.
    """
    if rows.shape[0] == 0:
        return
    starts = np.flatnonzero(np.concatenate([[True], (rows[1:] != rows[:-1]).any(axis=1)]))
    ends = np.append(starts[1:], rows.shape[0])
    members: dict[bytes, list[NDArray[np.intp]]] = {}
    patterns: dict[bytes, NDArray[np.bool_]] = {}
    for begin, end in zip(starts.tolist(), ends.tolist(), strict=True):
        key = rows[begin].tobytes()
        patterns.setdefault(key, rows[begin])
        members.setdefault(key, []).append(np.arange(begin, end))
    for key, parts in members.items():
        yield patterns[key], np.concatenate(parts)


def _held_positions(positions: FloatArray, valid: BoolArray) -> FloatArray:
    """(T, 3) positions with each missing frame holding the last seen one (zeros before the
    first): where a pair's line is drawn while one of its bodies is occluded."""
    index = np.where(valid, np.arange(len(valid)), 0)
    np.maximum.accumulate(index, out=index)
    return np.asarray(positions[index])
