"""Serialized `InteractionPhaseArray` messages, built in bulk from numpy arrays.

The live node publishes one array per frame and `analyze` writes one per frame into
results.mcap. Both use this encoder, so a live and an offline run produce the same
bytes for the same states, and neither builds hundreds of message objects per frame.

Why not rosbags' serializer per frame: the array's layout depends only on the pair list
(body names and kinds), which is fixed for a run; only stamps, the frame index, and the
per-pair state, probability and observed flag change. So the encoder serializes one
template with rosbags, locates the bytes of each varying field by serializing variants
that change just that field, and then writes new values straight into copies of the
template: the fields' little-endian bytes side by side, scattered into their columns with one
numpy assignment per batch of frames (live: one frame; offline: all of them). The layout itself
always comes from rosbags, never from hand-written CDR rules; a test checks the output
against rosbags' serializer for random values.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.common.stamps import seconds_to_stamp
from interaction_segmenter.io.typestore import MSG_PACKAGE, project_typestore
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model import PAIR_KINDS

PHASE_TYPE = f"{MSG_PACKAGE}/msg/InteractionPhase"
PHASE_ARRAY_TYPE = f"{MSG_PACKAGE}/msg/InteractionPhaseArray"

# InteractionPhase.kind constants (see InteractionPhase.msg).
KIND_FINGER_OBJECT = 0
KIND_OBJECT_OBJECT = 1
KIND_HAND_OBJECT = 2

# A byte pattern no template byte is forced to equal: every byte of a marked field differs.
_MARK_32 = 0x5A5A5A5A
_MARK_FLOAT = float(np.frombuffer(b"\x5a" * 8, dtype="<f8")[0])


@dataclass(frozen=True)
class PairSpec:
    """One entry of the phase array: pair kind and body names."""

    kind: int
    a: str
    b: str


def pair_specs(layout: PairLayout) -> list[PairSpec]:
    """Finger-object and object-object pairs of a layout, in the tracker's order."""
    kinds = {"finger_object": KIND_FINGER_OBJECT, "object_object": KIND_OBJECT_OBJECT}
    return [
        PairSpec(kinds[PAIR_KINDS[int(kind)]], a, b)
        for kind, (a, b) in zip(layout.kind, layout.names, strict=True)
    ]


def hand_pair_specs(layout: PairLayout) -> list[PairSpec]:
    return [PairSpec(KIND_HAND_OBJECT, hand, obj) for hand, obj in layout.hand_pairs]


def hand_pairs_observed(layout: PairLayout, pair_observed: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """(P, ...) -> (H, ...): a hand-object pair is observed when one of its finger pairs is."""
    return layout.hand_observed(pair_observed)


def _stamp_parts(stamps_s: NDArray[np.float64]) -> tuple[NDArray[np.int32], NDArray[np.uint32]]:
    """Seconds -> (sec, nanosec) with nanosec in [0, 1e9), as builtin_interfaces/Time."""
    sec, nanosec = seconds_to_stamp(stamps_s)
    return sec.astype(np.int32), nanosec.astype(np.uint32)


class PhaseArrayEncoder:
    """Encodes InteractionPhaseArray CDR bytes for a fixed list of pairs."""

    def __init__(self, pairs: Sequence[PairSpec]) -> None:
        self.pairs = tuple(pairs)
        self._store = project_typestore()
        base = self._serialize(self._message())
        self._template = np.frombuffer(base, dtype=np.uint8).copy()
        n = len(self.pairs)
        marks: dict[str, tuple[dict[str, Any], int, int]] = {
            # field -> (variant overrides, byte width, occurrences)
            "sec": ({"sec": _MARK_32}, 4, 1),
            "nanosec": ({"nanosec": _MARK_32}, 4, 1),
            "frame_index": ({"frame_index": _MARK_32 | (_MARK_32 << 32)}, 8, 1),
            "phase_sec": ({"phase_sec": _MARK_32}, 4, n),
            "phase_nanosec": ({"phase_nanosec": _MARK_32}, 4, n),
            "active": ({"active": True}, 1, n),
            "probability": ({"probability": _MARK_FLOAT}, 8, n),
            "observed": ({"observed": True}, 1, n),
        }
        self._offsets: dict[str, NDArray[np.intp]] = {}
        for name, (overrides, width, count) in marks.items():
            variant = np.frombuffer(self._serialize(self._message(**overrides)), dtype=np.uint8)
            changed = np.flatnonzero(variant != self._template)
            if changed.size != width * count:
                raise RuntimeError(
                    f"phase array layout: field {name} changed {changed.size} bytes, "
                    f"expected {width * count}"
                )
            starts = changed[::width]
            # Each occurrence must be `width` contiguous bytes.
            if not (changed.reshape(count, width) - starts[:, None] == _ranges(width)).all():
                raise RuntimeError(f"phase array layout: field {name} is not contiguous")
            self._offsets[name] = starts
        # Per field, the byte columns of its occurrences (occurrence-major), where
        # `encode_many` writes the field's little-endian bytes.
        self._columns = {
            name: (self._offsets[name][:, None] + _ranges(width)).ravel()
            for name, (_, width, _) in marks.items()
        }
        self._phase_columns = {  # (pairs, width): one row of byte columns per pair
            name: self._columns[name].reshape(n, marks[name][1])
            for name in ("phase_sec", "phase_nanosec")
        }

    def _message(
        self,
        sec: int = 0,
        nanosec: int = 0,
        frame_index: int = 0,
        phase_sec: int = 0,
        phase_nanosec: int = 0,
        active: bool = False,
        probability: float = 0.0,
        observed: bool = False,
    ) -> Any:
        types = self._store.types
        header_cls, time_cls = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
        phases = [
            types[PHASE_TYPE](
                header=header_cls(
                    stamp=time_cls(sec=phase_sec, nanosec=phase_nanosec), frame_id=""
                ),
                kind=pair.kind,
                a=pair.a,
                b=pair.b,
                active=active,
                probability=probability,
                observed=observed,
            )
            for pair in self.pairs
        ]
        return types[PHASE_ARRAY_TYPE](
            header=header_cls(stamp=time_cls(sec=sec, nanosec=nanosec), frame_id=""),
            frame_index=frame_index,
            phases=phases,
        )

    def _serialize(self, message: Any) -> bytes:
        return bytes(self._store.serialize_cdr(message, PHASE_ARRAY_TYPE))

    @property
    def message_size(self) -> int:
        return int(self._template.size)

    def encode(
        self,
        frame_index: int,
        stamp_s: float,
        active: NDArray[np.bool_],
        probability: NDArray[np.float64],
        observed: NDArray[np.bool_],
        state_stamp_s: float | None = None,
    ) -> bytes:
        """One frame. `state_stamp_s`: time the states refer to (fixed-lag), default stamp_s."""
        buffers = self.encode_many(
            np.array([frame_index]),
            np.array([stamp_s]),
            np.asarray(active)[None, :],
            np.asarray(probability)[None, :],
            np.asarray(observed)[None, :],
            None if state_stamp_s is None else np.array([state_stamp_s]),
        )
        return bytes(buffers[0])

    def encode_many(
        self,
        frame_indices: NDArray[np.integer[Any]],
        stamps_s: NDArray[np.float64],
        active: NDArray[np.bool_],
        probability: NDArray[np.float64],
        observed: NDArray[np.bool_],
        state_stamps_s: NDArray[np.float64] | None = None,
    ) -> NDArray[np.uint8]:
        """F frames at once -> (F, message_size) bytes; row f is frame f's message."""
        n_frames, n_pairs = len(frame_indices), len(self.pairs)
        for name, array in (("active", active), ("probability", probability)):
            if np.shape(array) != (n_frames, n_pairs):
                raise ValueError(f"{name} shape {np.shape(array)} != {(n_frames, n_pairs)}")
        sec, nanosec = _stamp_parts(stamps_s)
        state_sec, state_nanosec = (
            (sec, nanosec) if state_stamps_s is None else _stamp_parts(state_stamps_s)
        )
        out = np.tile(self._template, (n_frames, 1))
        columns, phase_columns = self._columns, self._phase_columns
        _put(out, columns["sec"], _bytes(sec[:, None], "<i4"))
        _put(out, columns["nanosec"], _bytes(nanosec[:, None], "<u4"))
        _put(out, columns["frame_index"], _bytes(np.asarray(frame_indices)[:, None], "<u8"))
        # Every phase of a frame has the same stamp: its bytes broadcast to every pair.
        _put(out, phase_columns["phase_sec"], _bytes(state_sec[:, None], "<i4")[:, None])
        _put(out, phase_columns["phase_nanosec"], _bytes(state_nanosec[:, None], "<u4")[:, None])
        _put(out, columns["active"], _bytes(active, "u1"))
        _put(out, columns["probability"], _bytes(probability, "<f8"))
        _put(out, columns["observed"], _bytes(observed, "u1"))
        return out


def _put(out: NDArray[np.uint8], columns: NDArray[np.intp], values: NDArray[np.uint8]) -> None:
    """out[:, columns] = values; for one frame (the live node's case) on the row itself,
    which numpy scatters three times faster than through a two-axis index."""
    if out.shape[0] == 1:
        out[0][columns] = values[0]
    else:
        out[:, columns] = values


def _bytes(values: Any, dtype: str) -> NDArray[np.uint8]:
    """(F, k) values -> (F, k * itemsize) bytes in `dtype` (little-endian)."""
    array = np.ascontiguousarray(values, dtype=dtype)
    return array.view(np.uint8).reshape(array.shape[0], -1)


def _ranges(width: int) -> NDArray[np.intp]:
    return np.arange(width, dtype=np.intp)[None, :]
