"""Every custom message type crosses a real DDS graph between two processes intact."""

from __future__ import annotations

import json
import signal
import subprocess

import pytest
from support.msg_samples import SAMPLES
from support.ros_env import REPO, VENV_PYTHON, isolated_ros_env

PEER = str(REPO / "test" / "support" / "dds_peer.py")

pytestmark = pytest.mark.ros


def test_every_custom_message_crosses_dds_between_processes() -> None:
    env = isolated_ros_env()
    publisher = subprocess.Popen([VENV_PYTHON, PEER, "publish"], env=env)
    try:
        echo = subprocess.run(
            [VENV_PYTHON, PEER, "echo"], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        publisher.send_signal(signal.SIGINT)
        publisher.wait(timeout=20)
    assert echo.returncode == 0, f"echo peer missed messages: {echo.stdout} {echo.stderr}"
    received = json.loads(echo.stdout.strip().splitlines()[-1])
    assert set(received) == set(SAMPLES)
    for name, expected in SAMPLES.items():
        assert received[name] == expected, name


def test_sample_values_would_catch_a_changed_field() -> None:
    # The comparison above is only meaningful if the samples set non-default values.
    for name, values in SAMPLES.items():
        assert any(v not in (0, "", False, [], {}) for v in values.values()), name
