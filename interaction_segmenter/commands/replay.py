"""`interaction-segmenter replay BAG`: publish a recorded bag on the live ROS graph."""

from __future__ import annotations

import argparse
import sys
import threading

from interaction_segmenter.ros.bag_player import (
    PlaybackOptions,
    opened_selection,
    play_selection,
    require_publishable,
    stop_on_signals,
)

EPILOG = """\
Messages are published as the recorded CDR bytes, on their recorded topics, with the recorded
receive-time spacing divided by --rate. /clock carries the bag time, so nodes can run with
use_sim_time:=true. With --loop the bag repeats (one mean message interval after each pass)
and /clock jumps back to the bag's start with every pass, like ros2 bag play --loop: the
messages, and so their header stamps, repeat unchanged and the clock stays consistent with
them. Publishers are reliable (which also serves
best-effort subscribers) and transient-local for topics recorded that way. Topics whose
message types have no Python classes here are skipped with a warning. Ctrl-C or SIGTERM stops
the replay (exit 0).
"""


def configure(parser: argparse.ArgumentParser) -> None:
    parser.epilog = EPILOG
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("bag", help="rosbag2 folder (MCAP or sqlite3) or a single .mcap file")
    parser.add_argument(
        "--rate", type=float, default=1.0, help="playback speed factor (default 1.0)"
    )
    parser.add_argument("--loop", action="store_true", help="repeat the bag until stopped")
    parser.add_argument(
        "--topics", nargs="+", metavar="TOPIC", help="replay only these topics (default: all)"
    )
    parser.add_argument(
        "--clock-hz",
        type=float,
        default=PlaybackOptions.clock_hz,
        help="/clock messages per wall second; 0 publishes no /clock (default %(default)g)",
    )
    parser.add_argument(
        "--wait-for-subscribers",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="before playing, wait up to SECONDS until every watched topic has a subscriber",
    )
    parser.add_argument(
        "--wait-topics",
        nargs="+",
        metavar="TOPIC",
        help="topics --wait-for-subscribers watches (default: every replayed topic)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument(
        "--allow-damaged",
        action="store_true",
        help="play what can be read of a damaged bag (default: refuse it)",
    )


def run(args: argparse.Namespace) -> int:
    options = PlaybackOptions(
        rate=args.rate,
        loop=args.loop,
        clock_hz=args.clock_hz,
        wait_for_subscribers_s=args.wait_for_subscribers,
        wait_topics=tuple(args.wait_topics) if args.wait_topics else None,
        progress_period_s=0.0 if args.quiet else 1.0,
        allow_damaged=args.allow_damaged,
    )
    with opened_selection(args.bag, args.topics, allow_damaged=args.allow_damaged) as selection:
        require_publishable(selection)
        # Only now, with the bag and options checked, do signals become "stop the replay".
        stop = threading.Event()
        stop_on_signals(stop)
        play_selection(selection, options, stop, sys.stderr)
    return 0
