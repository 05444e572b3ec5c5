"""How closely `replay` keeps the recording's schedule divided by --rate (wall-clock figures).

Run with `make bench`. The behaviour (every message byte-equal, in order, /clock on bag time)
is tested in test/ros/test_replay.py; here the arrival times at the subscriber are compared
with the bag's stamps divided by the rate, and the /clock ticks with their 200 Hz wall rate.
"""

from __future__ import annotations

import signal
import subprocess
from itertools import pairwise
from pathlib import Path

from support.bags import POSE, write_bag
from support.raw_listener import RawListener
from support.ros_env import VENV_PYTHON, isolated_ros_env

from interaction_segmenter.io.typestore import project_typestore

NS = 1_000_000_000
START_NS = 1_700_000_000 * NS
CLOCK = "rosgraph_msgs/msg/Clock"


def replay_command(bag: Path, *options: str) -> list[str]:
    return [VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag), *options]


def clock_values_ns(listener: RawListener) -> list[int]:
    store = project_typestore()
    stamps = (store.deserialize_cdr(r.raw, CLOCK).clock for r in listener.on("/clock"))
    return [s.sec * NS + s.nanosec for s in stamps]


def test_replay_keeps_the_scaled_schedule_and_ticks_the_clock(tmp_path: Path) -> None:
    stamps = [START_NS + i * 50_000_000 for i in range(41)]  # 2.0 s of bag time
    written = write_bag(tmp_path / "bag", ["/a", "/b"], stamps)
    env = isolated_ros_env()
    rate = 2.0
    with RawListener(env, {"/a": POSE, "/b": POSE, "/clock": CLOCK}) as listener:
        result = subprocess.run(
            replay_command(tmp_path / "bag", "--rate", str(rate), "--wait-for-subscribers", "20"),
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 0, result.stderr
        assert listener.wait_for(len(written), 30, topics=("/a", "/b")), result.stderr
        arrivals = [r.arrival for r in listener.on("/a")]
        clock = clock_values_ns(listener)
    span_error = (arrivals[-1] - arrivals[0]) / ((stamps[-1] - stamps[0]) / NS / rate) - 1
    largest_clock_step_s = max(b - a for a, b in pairwise(clock)) / NS
    clock_end_gap_s = (stamps[-1] - max(clock)) / NS
    print(
        f"\nreplay at rate {rate}: arrival span {100 * span_error:+.1f} % of the scaled bag span; "
        f"largest /clock step {1000 * largest_clock_step_s:.1f} ms of bag time "
        f"(200 Hz wall = {1000 * rate / 200:.0f} ms); last tick {1000 * clock_end_gap_s:.0f} ms "
        "before the bag's end"
    )
    assert abs(span_error) < 0.3
    assert largest_clock_step_s < 0.06
    assert clock_end_gap_s < 0.06


def test_loop_passes_follow_each_other_after_one_mean_interval(tmp_path: Path) -> None:
    stamps = [START_NS + i * 40_000_000 for i in range(5)]
    written = write_bag(tmp_path / "bag", ["/a"], stamps)
    env = isolated_ros_env()
    with RawListener(env, {"/a": POSE}) as listener:
        player = subprocess.Popen(
            replay_command(tmp_path / "bag", "--loop", "--wait-for-subscribers", "20"),
            env=env,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            looped = listener.wait_for(3 * len(written), 30, topics=("/a",))
            player.send_signal(signal.SIGINT)
            _out, err = player.communicate(timeout=20)
        finally:
            player.kill()
        assert looped, err
        arrivals = [r.arrival for r in listener.on("/a")]
    # 14 intervals of 40 ms for 15 messages over three passes.
    ratio = (arrivals[14] - arrivals[0]) / (14 * 0.040)
    print(f"\nloop: 15 messages over three passes in {ratio:.2f}x the recorded spacing")
    assert abs(ratio - 1) < 0.3
