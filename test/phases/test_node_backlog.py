"""A live interaction node that falls 3 s behind resumes without a time-jump reset, and says
what it shed (the node in its own process, with its shipped best-effort input).

The node process is stopped (SIGSTOP: a stall of its callbacks, as a machine hiccup or a long
pause would cause) while a tracker-like publisher goes on sending at real time, stamps on the
wall clock. The node is started with max_stamp_jump 1 s, so a gate that judged stamps against
stamps alone would read the 3 s the stamps advanced during the stall as a jump and reset.
The truth is what the test sent: how many samples, over which span of frames.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data
from support.ros_env import VENV_PYTHON, isolated_ros_env, joined_context

from interaction_segmenter.common.types import Scene
from interaction_segmenter.io.scene import save_scene
from interaction_segmenter.phases.live_results import decode_phase_arrays
from interaction_segmenter.phases.recorder import PhaseRecorder
from interaction_segmenter.ros.graph import BackgroundSpinner

pytestmark = pytest.mark.ros

RATE = 120.0
SCENE = Scene(
    rate_hz=RATE,
    pose_topic="/backlog/{body}/pose",
    hands={"hand": ("f1", "f2", "f3")},
    objects=("box", "plate"),
)
STALL_S = 3.0


def wait_for(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def pose(stamp_ns: int, k: int, body: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.pose.position.x = 0.1 * body + 0.001 * (k % 100)
    msg.pose.orientation.w = 1.0
    return msg


def values(report: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in report.status[0].values}


def test_a_node_stalled_for_3_s_resumes_without_a_reset_and_counts_what_it_shed(
    tmp_path: Path,
) -> None:
    scene_file = tmp_path / "scene.yaml"
    save_scene(SCENE, scene_file)
    env = isolated_ros_env()
    command = [VENV_PYTHON, "-m", "interaction_segmenter.phases.node", "--ros-args"]
    command += ["-p", f"scene_file:={scene_file}", "-p", "diagnostics_period:=0.25"]
    command += ["-p", "max_stamp_jump:=1.0"]
    node = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    context = joined_context(env)
    spinner = None
    bodies = SCENE.bodies
    try:
        recorder = PhaseRecorder("backlog_recorder", context=context)
        reports: list[tuple[float, DiagnosticArray]] = []  # (arrival, report)
        recorder.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda report: reports.append((time.monotonic(), report)),
            100,
        )
        publishers = [
            recorder.create_publisher(PoseStamped, SCENE.topic_of(b), qos_profile_sensor_data)
            for b in bodies
        ]
        spinner = BackgroundSpinner(recorder, context)
        wait_for(
            lambda: all(p.get_subscription_count() > 0 for p in publishers) and recorder.matched(),
            60,
            "the node to subscribe and publish",
        )

        k = 0  # frames sent; frame k is stamped stamp0 + k / RATE
        stamp0 = time.time_ns()

        def send_for(seconds: float) -> int:
            """Send `seconds` of frames from now, paced at real time; the samples sent."""
            start, first = time.monotonic(), k
            for j in range(round(seconds * RATE)):
                due = start + j / RATE
                while time.monotonic() < due:
                    time.sleep(max(0.0, min(0.002, due - time.monotonic())))
                publish_frame()
            return (k - first) * len(publishers)

        def publish_frame() -> None:
            nonlocal k
            stamp_ns = stamp0 + round(k * 1e9 / RATE)
            for b, publisher in enumerate(publishers):
                publisher.publish(pose(stamp_ns, k, b))
            k += 1

        def report_after(moment: float) -> dict[str, str] | None:
            fresh = [r for arrived, r in reports if arrived > moment]
            return values(fresh[-1]) if fresh else None

        # Warm-up until the node has seen every body, then quiet until it has taken all: its
        # counts at that report (`before`) are the baseline of what follows.
        while (report_after(0.0) or {}).get("bodies_never_seen", "x") != "":
            send_for(0.25)
        quiet_since = time.monotonic()

        def quiet() -> bool:  # two reports in a row with nothing new taken
            fresh = [values(r) for arrived, r in reports if arrived > quiet_since][-2:]
            keys = ("samples_sent", "samples_received", "frames")
            return len(fresh) == 2 and all(fresh[0][key] == fresh[1][key] for key in keys)

        wait_for(quiet, 60, "the node to take every warm-up sample")
        before = report_after(quiet_since)
        assert before is not None
        first_frame = k

        sent = send_for(1.0)
        node.send_signal(signal.SIGSTOP)  # the stall: the node takes nothing for 3 s
        stalled_at = k
        sent += send_for(STALL_S)
        node.send_signal(signal.SIGCONT)
        sent += send_for(3.0)
        finished = time.monotonic()

        def delta(status: dict[str, str], key: str) -> int:
            return int(status[key]) - int(before[key])

        # A node that is behind (a loaded machine) takes the newest samples a little later: a
        # report that has every sample accounted for, or one 10 s after the end.
        def settled() -> bool:
            last = report_after(finished + 0.5)
            if last is None:
                return False
            return delta(last, "samples_sent") == sent or reports[-1][0] > finished + 10

        wait_for(settled, 40, "a diagnostics report from after the end")
        assert node.poll() is None, "the node died"
        status = values(reports[-1][1])
        levels = [(int.from_bytes(r.status[0].level), r.status[0].message) for _, r in reports]
        phases = decode_phase_arrays(list(recorder.phases))
    finally:
        if spinner is not None:
            spinner.stop()
        context.try_shutdown()
        node.send_signal(signal.SIGCONT)
        node.terminate()
        log = (node.communicate(timeout=20)[0] or b"").decode()

    lost = delta(status, "samples_lost_in_transport")
    shed = delta(status, "frames_shed")
    computed = delta(status, "frames")
    print(
        f"\nsent {sent}; node: sent {delta(status, 'samples_sent')}, received "
        f"{delta(status, 'samples_received')}, lost in transport {lost}, accepted "
        f"{delta(status, 'samples_accepted')}; frames computed {computed}, shed {shed}; "
        f"time jumps {status['time_jumps']}, resets {status['resets_on_time_jump']}; "
        f"processing ms p50 {status.get('processing_ms_p50')}, callback ms p50 "
        f"{status.get('callback_ms_p50')}"
    )
    # No reset: the stamps advanced as far as the receive clock did.
    jumps = [line for line in log.splitlines() if "jumped" in line]
    assert status["time_jumps"] == "0" and status["resets_on_time_jump"] == "0", jumps
    assert not jumps
    # Every sample sent is accounted for: the publishers' sequence numbers count what the
    # stall lost (the input queue keeps each body's newest few), and the rest was received
    # and accepted (nothing in this stream is bad).
    assert delta(status, "samples_sent") == sent
    assert lost >= 0.8 * STALL_S * RATE * len(bodies)
    assert delta(status, "samples_received") == delta(status, "samples_accepted") == sent - lost
    # Load was shed in the stated way: frames due more than max_frame_skew + max_backlog behind
    # the newest sample were not computed, the rest of the span was. How many depends on which
    # samples of the stall the transport's buffers kept (seen: 138-563 frames shed); a
    # loaded machine may shed outside the stall too.
    assert shed > 0
    assert abs(computed + shed - (k - first_frame)) <= 0.2 * RATE  # the last skew wait
    # The node resumed at the present: it published phases of frames after the stall...
    resumed = stamp0 * 1e-9 + (stalled_at + STALL_S * RATE) / RATE
    assert (phases.times > resumed).any()
    # ...and its health said what happened, with the reason, while it happened.
    assert any(level == 2 and "lost in transport" in message for level, message in levels)
