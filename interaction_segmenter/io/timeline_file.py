"""One MCAP file for Foxglove: a command's input streams and its outputs on one timeline.

API
---
``write_timeline(path, bags, extra, allow_damaged=False)``
    ``bags``: (bag path, topics) pairs whose messages are copied as they are (raw CDR, their
    receive times; glove, poses, wrench); ``extra``: (topic, ROS type, log time ns, CDR bytes)
    of the command's own outputs (segments, stiffness). One file (not a rosbag2 folder), in
    log-time order, written with `io.mcap.writer.McapFile` under a temporary name and renamed:
    Foxglove opens it directly and rosbags / ``ros2 bag play`` read it.

Bags from different recordings keep their own clocks (each demonstration of
`learn-controller` starts near 0 on its own): their topics are prefixed with the bag's name
(``/demo0/ee/pose``) so they never mix; one bag keeps its topic names.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from interaction_segmenter.io.bag_source import opened_selection, read_messages
from interaction_segmenter.io.mcap.writer import McapFile, MessageBatch
from interaction_segmenter.io.outputs import atomic_path

Extra = tuple[str, str, int, bytes]  # topic, ROS type, log time ns, CDR


def bag_prefix(bag: Path) -> str:
    name = bag.stem if bag.is_file() else bag.name
    token = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "bag"
    return f"/{token if not token[0].isdigit() else '_' + token}"


def write_timeline(
    path: str | Path,
    bags: Sequence[tuple[Path, Sequence[str]]],
    extra: Sequence[Extra] = (),
    *,
    allow_damaged: bool = False,
) -> int:
    """Write the file; returns how many messages it holds."""
    messages: list[tuple[int, int, str, str, bytes]] = []  # log ns, order, topic, type, data
    prefixed = len(bags) > 1
    for bag, topics in bags:
        with opened_selection(bag, None, allow_damaged=allow_damaged) as selection:
            types = {t.name: t.msgtype for t in selection.info.topics if t.name in topics}
            prefix = bag_prefix(Path(bag)) if prefixed else ""
            for topic, log_ns, data in read_messages(selection, set(types)):
                messages.append((log_ns, len(messages), prefix + topic, types[topic], data))
    for topic, msgtype, log_ns, data in extra:
        messages.append((log_ns, len(messages), topic, msgtype, data))
    messages.sort()
    with atomic_path(path) as temporary, McapFile(temporary) as out:
        channels: dict[str, int] = {}
        batch = MessageBatch()
        for log_ns, _, topic, msgtype, data in messages:
            if topic not in channels:
                channels[topic] = out.add_channel(topic, msgtype)
            batch.add_bytes(channels[topic], log_ns, data)
        out.write(batch)
    return len(messages)
