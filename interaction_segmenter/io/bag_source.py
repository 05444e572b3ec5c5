"""Reading a rosbag2 (MCAP or sqlite3) for replay: what it holds, and its raw messages in order.

No rclpy here: the player node (`interaction_segmenter.ros.bag_player`) publishes what this
module reads. Messages stay the CDR bytes stored in the bag; nothing is deserialized.

API: `opened_selection(bag, topics)` (built from `open_bag`, `describe_bag`, `select_topics`)
gives a `Selection`; `read_messages(selection, topics)` yields its messages in bag order and
`Prefetcher` reads them ahead in a thread. Every problem with the bag or the topic names is a
`FileFormatError` naming the bag.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Collection, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection, QosDurability

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.common.stamps import NS_PER_S
from interaction_segmenter.io.typestore import project_typestore

Message = tuple[str, int, bytes]  # topic, bag receive time (ns), CDR bytes
# Read ahead in batches: a queue operation per message would cost more than the publish.
PREFETCH_BATCH = 256
PREFETCH_BATCHES = 64


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    message_count: int
    transient_local: bool  # recorded with a transient-local (latched) publisher


@dataclass(frozen=True)
class BagInfo:
    path: Path
    start_ns: int  # receive time of the first message
    end_ns: int  # receive time of the last message
    topics: tuple[TopicInfo, ...]

    @property
    def duration_s(self) -> float:
        return max(0, self.end_ns - self.start_ns) / NS_PER_S

    @property
    def message_count(self) -> int:
        return sum(topic.message_count for topic in self.topics)


@dataclass(frozen=True)
class Selection:
    """An opened bag and the topics chosen from it: everything checked, ready to play."""

    reader: AnyReader
    info: BagInfo
    topics: tuple[TopicInfo, ...]


def open_bag(path: str | Path) -> AnyReader:
    """An opened reader on a ROS 2 bag; any problem is a `FileFormatError` naming the bag."""
    bag = Path(path)
    if not bag.exists():
        raise FileFormatError(f"{bag}: no such bag (expected a rosbag2 folder or an .mcap file)")
    try:
        reader = AnyReader([bag], default_typestore=project_typestore())
        reader.open()
    except Exception as error:
        # rosbags signals bad bags with several exception types (missing metadata, bad
        # magic, malformed database, unknown storage): they all mean "cannot read this bag".
        raise FileFormatError(f"{bag}: cannot read the bag: {error}") from error
    if not reader.is2:
        reader.close()
        raise FileFormatError(
            f"{bag}: is a ROS 1 bag; its messages are not CDR. Convert it first: "
            f"rosbags-convert --src {bag} --dst <folder>"
        )
    return reader


def _transient_local(connection: Connection) -> bool:
    profiles = getattr(connection.ext, "offered_qos_profiles", None) or []
    return any(
        getattr(qos, "durability", None) == QosDurability.TRANSIENT_LOCAL for qos in profiles
    )


def describe_bag(reader: AnyReader, path: str | Path) -> BagInfo:
    """Topics (merged over connections), message counts and time span of an opened bag."""
    topics: dict[str, TopicInfo] = {}
    for connection in reader.connections:
        known = topics.get(connection.topic)
        if known is not None and known.msgtype != connection.msgtype:
            raise FileFormatError(
                f"{path}: topic {connection.topic} is recorded with two types "
                f"({known.msgtype}, {connection.msgtype}); cannot publish both on one topic"
            )
        topics[connection.topic] = TopicInfo(
            name=connection.topic,
            msgtype=connection.msgtype,
            message_count=connection.msgcount + (known.message_count if known else 0),
            transient_local=_transient_local(connection) or bool(known and known.transient_local),
        )
    # rosbags' end_time is one past the last message.
    start, end = (reader.start_time, reader.end_time - 1) if topics else (0, 0)
    return BagInfo(Path(path), start, end, tuple(topics[name] for name in sorted(topics)))


def select_topics(info: BagInfo, wanted: Sequence[str] | None) -> tuple[TopicInfo, ...]:
    """The bag's topics named in `wanted` (all when None); unknown names are a user error."""
    if wanted is None:
        return info.topics
    by_name = {topic.name: topic for topic in info.topics}
    # Relative names are taken from the root namespace, as the player node has no namespace.
    wanted = [name if name.startswith("/") else f"/{name}" for name in wanted]
    unknown = [name for name in wanted if name not in by_name]
    if unknown:
        listing = "\n  ".join(f"{t.name}  [{t.msgtype}]" for t in info.topics) or "(none)"
        raise FileFormatError(
            f"{info.path}: no topic {', '.join(unknown)} in this bag; its topics are:\n  {listing}"
        )
    return tuple(by_name[name] for name in dict.fromkeys(wanted))


def count_lost_messages(reader: AnyReader, topics: Sequence[TopicInfo]) -> dict[str, int]:
    """Per topic, how many of the messages the bag's index announces cannot be read.

    rosbags skips an unreadable chunk without a word, so a damaged bag plays (or reads) with
    holes unless the counts are checked; this reads the selected topics once (raw, no
    deserialising: about a tenth of a second per 100 000 messages).
    """
    names = {topic.name for topic in topics}
    connections = [c for c in reader.connections if c.topic in names]
    read: dict[str, int] = dict.fromkeys(names, 0)
    try:
        for connection, _, _ in reader.messages(connections=connections):
            read[connection.topic] += 1
    except Exception as error:  # rosbags raises assorted errors on bad chunks
        raise FileFormatError(f"cannot read the bag: {error}") from error
    return {
        t.name: t.message_count - read[t.name] for t in topics if read[t.name] < t.message_count
    }


@contextmanager
def opened_selection(
    bag: str | Path, topics: Sequence[str] | None = None, allow_damaged: bool = False
) -> Iterator[Selection]:
    """Open `bag` and pick `topics` (all when None); bad bags and names are `FileFormatError`s.

    A damaged bag (fewer readable messages than announced) is refused unless `allow_damaged`.
    """
    reader = open_bag(bag)
    try:
        info = describe_bag(reader, bag)
        selected = select_topics(info, topics)
        if not allow_damaged:
            try:
                lost = count_lost_messages(reader, selected)
            except FileFormatError as error:
                raise FileFormatError(f"{bag}: {error}") from error
            if lost:
                listed = ", ".join(f"{t} ({n})" for t, n in lost.items())
                raise FileFormatError(
                    f"{bag}: damaged bag: {sum(lost.values())} announced messages cannot be "
                    f"read ({listed}); --allow-damaged plays the rest"
                )
        yield Selection(reader, info, selected)
    finally:
        reader.close()


def read_messages(selection: Selection, topics: Collection[str]) -> Iterator[Message]:
    """The messages of `topics` in bag (receive time) order, as `bytes`."""
    connections = [c for c in selection.reader.connections if c.topic in topics]
    iterator = selection.reader.messages(connections=connections)
    while True:
        try:
            connection, stamp_ns, raw = next(iterator)
        except StopIteration:
            return
        except Exception as error:
            # A bag whose index opened fine can still hold a damaged chunk or page.
            raise FileFormatError(
                f"{selection.info.path}: the bag is damaged, reading stopped: {error}"
            ) from error
        # rclpy publishes raw only from `bytes` (a memoryview would be rejected).
        yield connection.topic, stamp_ns, raw if type(raw) is bytes else bytes(raw)


class Prefetcher:
    """Reads messages in a background thread.

    Loading one MCAP chunk takes tens of milliseconds; read in line it would hold back every
    message due meanwhile. The queue keeps up to PREFETCH_BATCH * PREFETCH_BATCHES messages
    ready, and errors raised while reading are re-raised to the consumer.
    """

    def __init__(self, source: Iterator[Message]) -> None:
        self._queue: queue.Queue[list[Message] | BaseException | None] = queue.Queue(
            maxsize=PREFETCH_BATCHES
        )
        self._cancel = threading.Event()
        self._thread = threading.Thread(
            target=self._fill, args=(source,), name="bag-reader", daemon=True
        )
        self._thread.start()

    def _put(self, item: list[Message] | BaseException | None) -> bool:
        while not self._cancel.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _fill(self, source: Iterator[Message]) -> None:
        batch: list[Message] = []
        try:
            for message in source:
                batch.append(message)
                if len(batch) >= PREFETCH_BATCH:
                    if not self._put(batch):
                        return
                    batch = []
            if not batch or self._put(batch):
                self._put(None)
        except BaseException as error:  # handed over to the consumer, which raises it
            self._put(error)

    def __iter__(self) -> Iterator[Message]:
        while True:
            item = self._queue.get()
            if item is None:
                return
            if isinstance(item, BaseException):
                raise item
            yield from item

    def close(self) -> None:
        self._cancel.set()
        self._thread.join(timeout=5)
