"""Replay throughput: 32 bodies x 120 Hz PoseStamped (3840 msg/s) into a subscriber process.

Run with `make bench`. Two replays of the same 10 s bag, each into a best-effort subscriber in
its own process (like the interaction node): at the recorded rate (does it keep the schedule?)
and as fast as it goes (how much headroom?). Figures are printed as ratios to the 3840 msg/s
the live benchmark needs.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
from support.bags import write_bag
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env

BODIES = 32
RATE_HZ = 120
SECONDS = 10
REQUIRED_MSG_S = BODIES * RATE_HZ
LISTENER = str(REPO / "test" / "support" / "raw_listener.py")
DONE = re.compile(
    r"done: (?P<count>\d+) messages in (?P<wall>[\d.]+) s .* max lag (?P<lag>[\d.]+) ms, "
    r"(?P<late>\d+) messages > 10 ms late"
)


def replay_into_subscriber(bag: Path, rate: float) -> dict[str, float]:
    env = isolated_ros_env()
    topics = [f"/mocap/body{b}/pose" for b in range(BODIES)]
    listener = subprocess.Popen(
        [VENV_PYTHON, LISTENER, "geometry_msgs/msg/PoseStamped", *topics],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert listener.stdout is not None and listener.stdout.readline().strip() == "listening"
        replay = subprocess.run(
            [
                *(VENV_PYTHON, "-m", "interaction_segmenter.cli", "replay", str(bag), "--quiet"),
                *("--rate", str(rate), "--wait-for-subscribers", "30"),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert replay.returncode == 0, replay.stderr
        time.sleep(0.5)
        listener.send_signal(signal.SIGINT)
        out, _ = listener.communicate(timeout=20)
    finally:
        listener.kill()
    done = DONE.search(replay.stderr)
    assert done, replay.stderr
    received = json.loads(out.strip().splitlines()[-1])
    return {
        "published": float(done["count"]),
        "wall_s": float(done["wall"]),
        "max_lag_ms": float(done["lag"]),
        "late": float(done["late"]),
        "received": float(received["count"]),
    }


@pytest.mark.ros
@pytest.mark.slow
def test_replay_keeps_up_with_32_bodies_at_120_hz(tmp_path: Path) -> None:
    stamps = [
        1_700_000_000_000_000_000 + f * 1_000_000_000 // RATE_HZ for f in range(RATE_HZ * SECONDS)
    ]
    written = write_bag(tmp_path / "bag", [f"/mocap/body{b}/pose" for b in range(BODIES)], stamps)
    span_s = (stamps[-1] - stamps[0]) / 1e9

    live = replay_into_subscriber(tmp_path / "bag", rate=1.0)
    flat_out = replay_into_subscriber(tmp_path / "bag", rate=1000.0)

    live_msg_s = live["published"] / live["wall_s"]
    max_msg_s = flat_out["published"] / flat_out["wall_s"]
    print()
    print(f"bag: {len(written)} PoseStamped, {BODIES} bodies x {RATE_HZ} Hz, {span_s:.1f} s")
    print(
        f"rate 1:    wall / bag span = {live['wall_s'] / span_s:.3f}, "
        f"sent {live_msg_s:.0f} msg/s = {live_msg_s / REQUIRED_MSG_S:.2f} x required, "
        f"max lag {live['max_lag_ms']:.1f} ms, {live['late']:.0f} messages > 10 ms late "
        f"({live['late'] / len(written):.2%}), received {live['received'] / len(written):.2%}"
    )
    print(
        f"flat out:  {max_msg_s:.0f} msg/s = {max_msg_s / REQUIRED_MSG_S:.1f} x required "
        f"({REQUIRED_MSG_S} msg/s), received {flat_out['received'] / len(written):.2%} "
        f"(best-effort subscriber)"
    )
    assert live["published"] == flat_out["published"] == len(written)
    assert live["wall_s"] / span_s < 1.05, "the player fell behind the recorded schedule"
    assert max_msg_s > REQUIRED_MSG_S
