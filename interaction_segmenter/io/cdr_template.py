"""CDR bytes of many messages of one fixed layout, built in bulk from numpy arrays.

A results file holds hundreds of thousands of messages whose layout never changes within a run
(a body's PoseStamped, a TFMessage over the same bodies, a MarkerArray over the same pairs):
only stamps, positions and rotations vary. Building a rosbags message object per message and
serializing it costs tens of microseconds each; writing the varying values into copies of one
serialized template costs a few numpy assignments per batch.

How the layout is found: `FixedLayout` serializes the message once with every varying field at
0 (the template) and once per field with that field set to a marker value whose every byte
differs from 0; the bytes that changed are that field's slots, in serialization order. The
layout therefore always comes from rosbags' serializer, never from hand-written CDR rules
(alignment, string lengths, sequence counts), and a test compares the output with rosbags for
random values. Only fixed-size scalar fields can vary (a field that changed the message size
is refused): strings and sequence lengths are part of the template. A field may have no slot
(a MarkerArray of DELETEs only has no points).

API
---
``FixedLayout(msgtype, build, fields)``
    ``build(values)`` returns the rosbags message with each varying field set to
    ``values[name]`` wherever that field appears (every slot of it); ``fields`` maps each name
    to its numpy dtype (``"<i4"``, ``"<u4"``, ``"<f8"``, ``"<f4"``, ``"u1"``).
``layout.encode(values) -> (F, size) uint8``
    ``values[name]``: (F, slots) or (F,) (one value for every slot of the row); row f is the
    CDR bytes of message f. ``layout.slots(name)`` is the number of slots of a field.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from interaction_segmenter.io.typestore import project_typestore

# Every byte 0x5A: differs from the 0 of the template in every byte, for every width.
_MARK_BYTES = b"\x5a" * 8


def _mark(dtype: np.dtype[Any]) -> int | float | bool:
    if dtype.kind == "b":
        return True  # serialized as 0x01: still differs from False
    value = np.frombuffer(_MARK_BYTES[: dtype.itemsize], dtype=dtype)[0]
    return value.item()


class FixedLayout:
    """Encodes messages of one layout whose `fields` vary (see the module docstring)."""

    def __init__(
        self,
        msgtype: str,
        build: Callable[[Mapping[str, Any]], Any],
        fields: Mapping[str, str],
    ) -> None:
        self.msgtype = msgtype
        self._store = project_typestore()
        self._dtypes = {name: np.dtype(code) for name, code in fields.items()}
        zeros = {name: (False if d.kind == "b" else 0) for name, d in self._dtypes.items()}
        self._template = self._serialize(build(zeros))
        self._columns: dict[str, NDArray[np.intp]] = {}
        for name, dtype in self._dtypes.items():
            variant = self._serialize(build({**zeros, name: _mark(dtype)}))
            if variant.size != self._template.size:
                raise ValueError(f"{msgtype}: field {name} changes the message size")
            changed = np.flatnonzero(variant != self._template)
            width = dtype.itemsize
            if changed.size % width:
                raise ValueError(f"{msgtype}: field {name} changed {changed.size} bytes")
            groups = changed.reshape(-1, width)
            if not (groups - groups[:, :1] == np.arange(width)).all():
                raise ValueError(f"{msgtype}: a slot of field {name} is not contiguous")
            self._columns[name] = groups  # (slots, width) byte positions

    def _serialize(self, message: Any) -> NDArray[np.uint8]:
        raw = self._store.serialize_cdr(message, self.msgtype)
        return np.frombuffer(bytes(raw), dtype=np.uint8).copy()

    @property
    def size(self) -> int:
        return int(self._template.size)

    def slots(self, name: str) -> int:
        return int(self._columns[name].shape[0])

    def encode(self, values: Mapping[str, ArrayLike]) -> NDArray[np.uint8]:
        """Rows of CDR bytes, one per message (every varying field must be given)."""
        missing = set(self._columns) - set(values)
        if missing:
            raise ValueError(f"{self.msgtype}: no values for {sorted(missing)}")
        arrays = {name: np.asarray(values[name]) for name in self._columns}
        n = len(next(iter(arrays.values()))) if arrays else 0
        out = np.tile(self._template, (n, 1))
        for name, array in arrays.items():
            columns, dtype = self._columns[name], self._dtypes[name]
            slots = columns.shape[0]
            if array.ndim == 1:
                array = np.repeat(array[:, None], slots, axis=1)
            if array.shape != (n, slots):
                raise ValueError(f"{self.msgtype}: {name} shape {array.shape} != {(n, slots)}")
            little = np.ascontiguousarray(array, dtype=dtype.newbyteorder("<"))
            out[:, columns.ravel()] = little.view(np.uint8).reshape(n, -1)
        return out
