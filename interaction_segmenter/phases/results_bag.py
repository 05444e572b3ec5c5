"""results.mcap: the live node's output topics, written by the offline analysis.

Topics and types are those of the interaction node (default namespace), so the bag can be
opened in Foxglove or replayed next to the input bag:

* `/interaction_phases` InteractionPhaseArray per frame (finger-object, object-object);
* `/hand_phases` InteractionPhaseArray per frame (hand-object, finger vote);
* `/constraints` ConstraintArray at the frames the node would publish them.

Messages are stamped, and logged, at their frame times.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer

from interaction_segmenter.common.stamps import seconds_to_nanoseconds
from interaction_segmenter.common.types import BoolArray, FloatArray
from interaction_segmenter.io.outputs import build_dir_atomic
from interaction_segmenter.io.typestore import project_typestore
from interaction_segmenter.phases.constraint_messages import CONSTRAINT_ARRAY_TYPE
from interaction_segmenter.phases.messages import PHASE_ARRAY_TYPE, PhaseArrayEncoder

PHASES_TOPIC = "/interaction_phases"
HAND_PHASES_TOPIC = "/hand_phases"
CONSTRAINTS_TOPIC = "/constraints"
_CHUNK_FRAMES = 2048  # frames encoded per numpy batch: bounds memory on long recordings


def write_results_bag(
    path: Path,
    frame_indices: NDArray[np.int64],
    times: FloatArray,
    phases: tuple[PhaseArrayEncoder, BoolArray, FloatArray, BoolArray],
    hand_phases: tuple[PhaseArrayEncoder, BoolArray, FloatArray, BoolArray],
    constraint_messages: Sequence[tuple[float, bytes]],
    progress: Callable[[int], None] | None = None,
) -> None:
    """Write the bag. `phases` / `hand_phases`: (encoder, states, probabilities, observed),
    each array (pairs, frames). `constraint_messages`: (stamp s, ConstraintArray CDR bytes)."""
    if path.exists():
        raise FileExistsError(f"{path} exists; remove it first")
    # Built under a temporary name and renamed when complete: never a half-written bag.
    build_dir_atomic(
        path,
        lambda staging: _write(
            staging, frame_indices, times, phases, hand_phases, constraint_messages, progress
        ),
    )


def _write(
    path: Path,
    frame_indices: NDArray[np.int64],
    times: FloatArray,
    phases: tuple[PhaseArrayEncoder, BoolArray, FloatArray, BoolArray],
    hand_phases: tuple[PhaseArrayEncoder, BoolArray, FloatArray, BoolArray],
    constraint_messages: Sequence[tuple[float, bytes]],
    progress: Callable[[int], None] | None,
) -> None:
    store = project_typestore()
    log_ns = seconds_to_nanoseconds(times)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        phase_conn = writer.add_connection(PHASES_TOPIC, PHASE_ARRAY_TYPE, typestore=store)
        hand_conn = writer.add_connection(HAND_PHASES_TOPIC, PHASE_ARRAY_TYPE, typestore=store)
        constraint_conn = writer.add_connection(
            CONSTRAINTS_TOPIC, CONSTRAINT_ARRAY_TYPE, typestore=store
        )
        pending = sorted(constraint_messages, key=lambda item: item[0])
        next_constraint = 0
        for start in range(0, len(times), _CHUNK_FRAMES):
            stop = min(start + _CHUNK_FRAMES, len(times))
            chunk = slice(start, stop)
            rows = []
            for encoder, states, probabilities, observed in (phases, hand_phases):
                rows.append(
                    encoder.encode_many(
                        frame_indices[chunk],
                        times[chunk],
                        states[:, chunk].T,
                        probabilities[:, chunk].T,
                        observed[:, chunk].T,
                    )
                )
            for offset in range(stop - start):
                frame = start + offset
                writer.write(phase_conn, int(log_ns[frame]), rows[0][offset].tobytes())
                writer.write(hand_conn, int(log_ns[frame]), rows[1][offset].tobytes())
                while (
                    next_constraint < len(pending) and pending[next_constraint][0] <= times[frame]
                ):
                    stamp, data = pending[next_constraint]
                    writer.write(constraint_conn, int(seconds_to_nanoseconds(stamp)), data)
                    next_constraint += 1
            if progress is not None:
                progress(stop - start)
        for stamp, data in pending[next_constraint:]:
            writer.write(constraint_conn, int(seconds_to_nanoseconds(stamp)), data)
