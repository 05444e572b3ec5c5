"""Bag player: publishes a rosbag2 (MCAP or sqlite3) on the live graph with its recorded timing.

Messages go out as the CDR bytes stored in the bag (``Publisher.publish(bytes)`` is rclpy's
raw publish), so nothing is deserialized and a subscriber gets the recorded bytes (DDS pads
a payload to a multiple of 4 bytes, as for every message). The bag is read by
`interaction_segmenter.io.bag_source`, ahead of time in a thread.

Timing follows the bag's receive (log) time scaled by ``rate``; every message is scheduled
against a monotonic clock anchored at the first one, so a player that falls behind catches up
by publishing without sleeping instead of drifting.

``/clock`` (rosgraph_msgs/Clock) carries the playback time, so nodes can run with
``use_sim_time``. It is published at ``clock_hz`` per wall second and is never ahead of the
data: while waiting for the next message it advances with the wall clock, and when a message
is due it equals that message's bag time.

Looping: each pass starts one mean message interval after the previous one ended, and
``/clock`` jumps back to the bag's start with it, as ``ros2 bag play --loop`` does: the
messages (and so their header stamps) repeat unchanged, and the clock stays consistent with
them. Nodes see the jump through their clock's jump callbacks (the interaction node resets).

API: `play_bag` (all in one) = `bag_source.opened_selection` + `play_selection` (which joins
the graph and runs a `BagPlayer`); `stop_on_signals`; `message_class`.
"""

from __future__ import annotations

import importlib
import math
import re
import signal
import sys
import threading
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, ClassVar, TextIO

from interaction_segmenter.common.errors import UserFacingError
from interaction_segmenter.io.bag_source import (
    NS_PER_S,
    BagInfo,
    Prefetcher,
    Selection,
    opened_selection,
    read_messages,
)

CLOCK_TOPIC = "/clock"
# Deep enough to absorb a burst of a 32-body 120 Hz stream while a reliable reader catches up.
DEFAULT_QUEUE_DEPTH = 1000


class ReplayWarning(UserWarning):
    """Something in the bag is left out of the replay (e.g. a type without Python classes)."""


@dataclass(frozen=True)
class PlaybackOptions:
    rate: float = 1.0
    loop: bool = False
    clock_hz: float = 200.0  # 0: no /clock
    wait_for_subscribers_s: float = 0.0
    wait_topics: tuple[str, ...] | None = None  # None: every replayed topic
    progress_period_s: float = 1.0  # 0: no progress lines
    allow_damaged: bool = False  # play what can be read of a damaged bag

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise UserFacingError(f"--rate must be a positive number, got {self.rate}")
        if self.clock_hz < 0:
            raise UserFacingError(f"--clock-hz must be >= 0, got {self.clock_hz}")
        if self.wait_for_subscribers_s < 0:
            raise UserFacingError(
                f"--wait-for-subscribers must be >= 0, got {self.wait_for_subscribers_s}"
            )


@dataclass
class PlaybackStats:
    published: int = 0
    clock_ticks: int = 0
    passes: int = 0
    wall_s: float = 0.0
    max_lag_s: float = 0.0  # latest a message went out after its scheduled time
    late_messages: int = 0  # messages sent more than LATE_S after their scheduled time
    interrupted: bool = False

    LATE_S: ClassVar[float] = 0.010


# The message packages the suite knows. A bag names its types, and resolving one imports a
# Python module of that name: only these packages are ever imported (a bag's `this/msg/Zen`
# must not run `import this`).
KNOWN_MESSAGE_PACKAGES = frozenset(
    {
        "builtin_interfaces",
        "diagnostic_msgs",
        "geometry_msgs",
        "interaction_segmenter_msgs",
        "nav_msgs",
        "rcl_interfaces",
        "rosgraph_msgs",
        "sensor_msgs",
        "std_msgs",
        "tf2_msgs",
        "trajectory_msgs",
        "visualization_msgs",
    }
)
_MESSAGE_NAME = re.compile(r"[A-Z][A-Za-z0-9]*")


def message_class(msgtype: str) -> type | None:
    """The generated rclpy class of `pkg/msg/Name` of a known package, or None when the package
    is not one the suite knows or its classes are not installed."""
    parts = msgtype.split("/")
    if len(parts) != 3 or parts[0] not in KNOWN_MESSAGE_PACKAGES or parts[1] != "msg":
        return None
    package, kind, name = parts
    if not _MESSAGE_NAME.fullmatch(name):
        return None
    try:
        module = importlib.import_module(f"{package}.{kind}")
    except ImportError:
        return None
    candidate = getattr(module, name, None)
    return candidate if isinstance(candidate, type) else None


class _Progress:
    """A progress line every `period_s` wall seconds (overwritten in place on a terminal)."""

    def __init__(self, stream: TextIO, period_s: float, total_s: float) -> None:
        self.stream = stream
        self.period_s = period_s
        self.total_s = total_s
        self.in_place = stream.isatty()
        self.next_at = time.monotonic() + period_s
        self.last_count = 0
        self.last_at = time.monotonic()

    def maybe_print(self, now: float, bag_elapsed_s: float, stats: PlaybackStats) -> None:
        if self.period_s <= 0 or now < self.next_at:
            return
        rate = (stats.published - self.last_count) / max(now - self.last_at, 1e-9)
        line = (
            f"replay: {bag_elapsed_s:7.1f} / {self.total_s:.1f} s bag time, "
            f"{stats.published} messages, {rate:.0f} msg/s, max lag {stats.max_lag_s * 1e3:.1f} ms"
        )
        self.stream.write(("\r" + line) if self.in_place else (line + "\n"))
        self.stream.flush()
        self.last_count, self.last_at = stats.published, now
        self.next_at = now + self.period_s

    def finish(self) -> None:
        if self.in_place and self.period_s > 0:
            self.stream.write("\n")


class BagPlayer:
    """Publishes the selected topics of an opened bag through `node` (an rclpy Node)."""

    def __init__(
        self,
        node: Any,
        selection: Selection,
        options: PlaybackOptions,
        stop: threading.Event,
        out: TextIO = sys.stderr,
    ) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock

        self.node = node
        self.selection = selection
        self.info = selection.info
        self.options = options
        self.stop = stop
        self.out = out
        self.skipped: dict[str, str] = {}  # topic -> msgtype without Python classes
        self.publishers: dict[str, Any] = {}
        self.types = {topic.name: topic.msgtype for topic in selection.topics}
        for topic in selection.topics:
            cls = message_class(topic.msgtype)
            if cls is None:
                self.skipped[topic.name] = topic.msgtype
                continue
            # Reliable publishers serve both reliable and best-effort subscribers.
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=DEFAULT_QUEUE_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=(
                    DurabilityPolicy.TRANSIENT_LOCAL
                    if topic.transient_local
                    else DurabilityPolicy.VOLATILE
                ),
            )
            try:
                self.publishers[topic.name] = node.create_publisher(cls, topic.name, qos)
            except Exception as error:  # e.g. Python classes without their C type support
                self.skipped[topic.name] = f"{topic.msgtype}: {error}"
        if self.skipped:
            names = ", ".join(f"{t} [{m}]" for t, m in sorted(self.skipped.items()))
            warnings.warn(
                f"skipping {len(self.skipped)} topic(s) that cannot be published here (no "
                f"Python message classes installed for their types): {names}",
                ReplayWarning,
                stacklevel=2,
            )
        self._clock_type = Clock
        self.clock_publisher = (
            node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=10))
            if options.clock_hz > 0
            else None
        )
        self.played_topics = tuple(t for t in selection.topics if t.name in self.publishers)
        self._last_clock_ns = -1
        self._clock_period_s = 1.0 / options.clock_hz if options.clock_hz > 0 else None
        self._next_clock_wall = 0.0
        self._anchor_bag_ns: int | None = None  # playback time of the first message ...
        self._anchor_wall = 0.0  # ... and the monotonic time it went out

    # -- clock -------------------------------------------------------------------------------

    def _publish_clock(self, bag_ns: int) -> None:
        if self.clock_publisher is None or bag_ns <= self._last_clock_ns:
            return
        msg = self._clock_type()
        msg.clock.sec, msg.clock.nanosec = divmod(bag_ns, NS_PER_S)
        self.clock_publisher.publish(msg)
        self._last_clock_ns = bag_ns

    # -- waiting -----------------------------------------------------------------------------

    def wait_for_subscribers(self) -> None:
        """Hold playback until the watched topics have a subscriber (or the wait times out)."""
        limit = self.options.wait_for_subscribers_s
        if limit <= 0:
            return
        watched = self.options.wait_topics
        names = [n for n in (watched or self.publishers) if n in self.publishers]
        self.out.write(
            f"replay: waiting up to {limit:g} s for subscribers on {len(names)} topic(s)\n"
        )
        deadline = time.monotonic() + limit
        missing = names
        mismatched: dict[str, set[str]] = {}
        while not self.stop.is_set():
            missing = [n for n in names if self.publishers[n].get_subscription_count() == 0]
            mismatched = self._subscribed_with_other_types(missing)
            if not missing or mismatched or time.monotonic() >= deadline:
                break
            self.stop.wait(0.05)
        if mismatched:
            # A subscriber of another type never matches: say so instead of waiting it out.
            listed = "; ".join(
                f"{topic}: the bag has {self.types[topic]}, subscribers want {', '.join(sorted(t))}"
                for topic, t in mismatched.items()
            )
            self.out.write(f"replay: type mismatch, those subscribers get nothing: {listed}\n")
        if missing and not self.stop.is_set():
            self.out.write(f"replay: still no subscriber on {', '.join(missing)}; playing anyway\n")
        elif not self.stop.is_set():
            # The subscriber side matches our writers a moment after we match them.
            self.stop.wait(0.3)

    def _subscribed_with_other_types(self, topics: Sequence[str]) -> dict[str, set[str]]:
        """Topics whose only subscribers want another message type than the bag's."""
        found = {}
        for topic in topics:
            wanted = {info.topic_type for info in self.node.get_subscriptions_info_by_topic(topic)}
            if wanted and self.types[topic] not in wanted:
                found[topic] = wanted
        return found

    # -- playback ----------------------------------------------------------------------------

    def play(self) -> PlaybackStats:
        """Publish until the bag ends (every pass, with `loop`) or `stop` is set."""
        stats = PlaybackStats()
        if not self.publishers:
            return stats
        progress = _Progress(self.out, self.options.progress_period_s, self.info.duration_s)
        offset_ns = 0  # where the current pass starts on the wall schedule, after the first
        started = time.monotonic()
        while not self.stop.is_set():
            period_ns = self._play_pass(offset_ns, stats, progress)
            if self.stop.is_set() or period_ns is None:
                break
            stats.passes += 1
            if not self.options.loop:
                break
            offset_ns += period_ns
        stats.wall_s = time.monotonic() - started
        stats.interrupted = self.stop.is_set()
        progress.finish()
        if not stats.interrupted:
            self._flush()
        return stats

    def _tick_clock(self, now: float, bag_ns: int, stats: PlaybackStats) -> None:
        if self._clock_period_s is not None and now >= self._next_clock_wall:
            self._publish_clock(bag_ns)
            stats.clock_ticks += 1
            self._next_clock_wall = now + self._clock_period_s

    def _play_pass(self, offset_ns: int, stats: PlaybackStats, progress: _Progress) -> int | None:
        """One pass over the bag, `offset_ns` after the first pass on the wall schedule.

        Returns the pass's length on the schedule (its span plus one mean message interval).
        """
        rate = self.options.rate
        monotonic = time.monotonic
        publishers = self.publishers
        first_ns: int | None = None
        last_ns = 0
        count = 0
        prefetched = Prefetcher(read_messages(self.selection, self.publishers))
        try:
            for topic, stamp_ns, raw in prefetched:
                playback_ns = stamp_ns + offset_ns  # where the message is on the schedule
                if self._anchor_bag_ns is None:
                    # Every message is scheduled relative to the first one: no drift.
                    self._anchor_bag_ns, self._anchor_wall = playback_ns, monotonic()
                    self._publish_clock(stamp_ns)
                    self._next_clock_wall = self._anchor_wall + (self._clock_period_s or 0.0)
                elif first_ns is None:
                    # A new loop pass: the clock goes back to the bag's start with the messages
                    # (their header stamps repeat too), as ros2 bag play --loop does.
                    self._last_clock_ns = -1
                    self._publish_clock(stamp_ns)
                due = self._anchor_wall + (playback_ns - self._anchor_bag_ns) / NS_PER_S / rate
                now = monotonic()
                # Sleep only while ahead of schedule (never when behind), waking for clock ticks;
                # the clock follows the wall clock there but never passes the next message.
                while now < due:
                    wake = due if self._clock_period_s is None else min(due, self._next_clock_wall)
                    if self.stop.wait(wake - now):
                        return None
                    now = monotonic()
                    elapsed_ns = int((now - self._anchor_wall) * rate * NS_PER_S)
                    reached_ns = min(self._anchor_bag_ns + elapsed_ns, playback_ns)
                    self._tick_clock(now, reached_ns - offset_ns, stats)
                if self.stop.is_set():
                    return None
                self._tick_clock(now, stamp_ns, stats)
                publishers[topic].publish(raw)
                stats.published += 1
                lag = now - due
                stats.max_lag_s = max(stats.max_lag_s, lag)
                if lag > PlaybackStats.LATE_S:
                    stats.late_messages += 1
                if first_ns is None:
                    first_ns = stamp_ns
                last_ns = stamp_ns
                count += 1
                progress.maybe_print(now, (stamp_ns - self.info.start_ns) / NS_PER_S, stats)
        finally:
            prefetched.close()
        if first_ns is None:
            return None
        span_ns = last_ns - first_ns
        mean_gap_ns = span_ns // (count - 1) if count > 1 else NS_PER_S
        return span_ns + max(mean_gap_ns, 1)

    def _flush(self, timeout_s: float = 2.0) -> None:
        """Give reliable subscribers a moment to acknowledge the last messages before we exit."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        for publisher in self.publishers.values():
            remaining = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * NS_PER_S)))


def _print_summary(info: BagInfo, player: BagPlayer, options: PlaybackOptions, out: TextIO) -> None:
    out.write(
        f"replay: {info.path}: {len(info.topics)} topics, {info.message_count} messages, "
        f"{info.duration_s:.2f} s; playing {len(player.played_topics)} topics at rate "
        f"{options.rate:g}{' in a loop' if options.loop else ''}"
        f"{'' if player.clock_publisher is None else f', /clock at {options.clock_hz:g} Hz'}\n"
    )
    for topic in player.played_topics:
        out.write(f"  {topic.name}  [{topic.msgtype}]  {topic.message_count} messages\n")
    for name, msgtype in sorted(player.skipped.items()):
        out.write(f"  {name}  [{msgtype}]  skipped: cannot publish this type\n")
    out.flush()


def play_bag(
    bag: str | Path,
    options: PlaybackOptions,
    stop: threading.Event,
    topics: Sequence[str] | None = None,
    out: TextIO = sys.stderr,
) -> PlaybackStats:
    """Replay `bag` until it ends (or forever with `loop`) or `stop` is set.

    Bag and option errors are raised as `UserFacingError` before anything joins the graph.
    rclpy's signal handlers are not installed: the caller decides what stops the replay
    (`stop_on_signals` makes SIGINT and SIGTERM set `stop`).
    """
    with opened_selection(bag, topics, allow_damaged=options.allow_damaged) as selection:
        return play_selection(selection, options, stop, out)


def stop_on_signals(stop: threading.Event) -> None:
    """Make SIGINT and SIGTERM set `stop`: playback then ends at its next wake-up, cleanly.

    Installed for the rest of the process, so a signal that arrives while the player shuts
    down cannot interrupt the shutdown either.
    """

    def request_stop(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, request_stop)


def require_publishable(selection: Selection) -> None:
    """A user error, before anything joins the graph, when no selected topic has Python classes."""
    if not any(message_class(topic.msgtype) for topic in selection.topics):
        types = ", ".join(sorted({topic.msgtype for topic in selection.topics})) or "no topics"
        raise UserFacingError(
            f"{selection.info.path}: nothing to play: no Python message classes installed "
            f"for {types}"
        )


def play_selection(
    selection: Selection, options: PlaybackOptions, stop: threading.Event, out: TextIO
) -> PlaybackStats:
    """Join the graph as node `bag_player` and play `selection` (see `play_bag`)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    require_publishable(selection)
    info = selection.info
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    # A due message must not wait the default 5 ms for the bag-reader thread to hand over the
    # GIL while it parses a chunk.
    previous_switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    try:
        node = rclpy.create_node("bag_player", context=context)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ReplayWarning)
                player = BagPlayer(node, selection, options, stop, out)
            for warning in caught:
                out.write(f"replay: warning: {warning.message}\n")
            _print_summary(info, player, options, out)
            if not player.publishers:
                raise UserFacingError(f"{info.path}: nothing to play (no topic can be published)")
            player.wait_for_subscribers()
            stats = player.play()
            out.write(
                f"replay: {'stopped' if stats.interrupted else 'done'}: {stats.published} "
                f"messages in {stats.wall_s:.2f} s "
                f"({stats.published / max(stats.wall_s, 1e-9):.0f} msg/s), "
                f"{stats.passes} full pass(es), max lag {stats.max_lag_s * 1e3:.1f} ms, "
                f"{stats.late_messages} messages > {PlaybackStats.LATE_S * 1e3:.0f} ms late\n"
            )
            out.flush()
            return stats
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()
        sys.setswitchinterval(previous_switch_interval)
