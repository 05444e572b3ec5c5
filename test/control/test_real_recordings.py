"""The repetition detector and the learned controller on the real peeling recordings against
the authors' labels (state 3 runs are the peel strokes, read from the forces: docs/control.md).
Skipped without the recordings (`<repo>/../shared/real`, or INTERACTION_SEGMENTER_REAL_DIR)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from interaction_segmenter.control.demo import resample_demo
from interaction_segmenter.control.learn import learn, rest_noise
from interaction_segmenter.control.recording import demo_from_recording
from interaction_segmenter.control.repetition import contacts
from interaction_segmenter.control.settings import ControlSettings
from interaction_segmenter.io.bag_reader import read_recording
from interaction_segmenter.io.scene import load_scene

REAL = Path(
    os.environ.get(
        "INTERACTION_SEGMENTER_REAL_DIR",
        Path(__file__).resolve().parents[2] / ".." / "shared" / "real",
    )
)
PEELING = REAL / "peeling"


@pytest.mark.skipif(not PEELING.is_dir(), reason="real recordings not available")
@pytest.mark.parametrize("demo", ["demo_1", "demo_2"])
def test_every_detected_contact_is_a_labelled_stroke(demo: str) -> None:
    settings = ControlSettings()
    folder = PEELING / demo
    recording, _ = read_recording(
        str(folder / "bag"), load_scene(folder / "scene.yaml"), warn=False
    )
    frames = resample_demo(demo_from_recording(recording, demo), settings.rate_hz)
    noise, _ = rest_noise([frames], settings.bias_window_s)
    found = contacts(frames, noise, settings.frames(settings.mode_window_s))
    strokes = [
        (s["t_start"], s["t_end"])
        for s in json.loads((folder / "labels.json").read_text())["segments"]
        if s["label"] == "3"
    ]
    spans = [(frames.times[a], frames.times[b - 1]) for a, b in found]

    def overlaps(x: tuple[float, float], y: tuple[float, float]) -> bool:
        return x[0] < y[1] and y[0] < x[1]

    assert len(found) >= 2
    assert all(any(overlaps(c, s) for s in strokes) for c in spans)  # no contact off a stroke
    covered = sum(any(overlaps(s, c) for c in spans) for s in strokes)
    assert covered / len(strokes) >= 0.9  # measured 18 of 18, 12 of 13


@pytest.mark.skipif(not PEELING.is_dir(), reason="real recordings not available")
def test_peel_strokes_are_force_controlled_in_the_tool_frame() -> None:
    """The stroke force points along +x of the world in one demonstration and -x in the other
    (the peeler held the other way round): it repeats only in the tool's own frame, and there
    every force-controlled segment lies on a labelled stroke."""
    demos, strokes = [], []
    for demo in ("demo_1", "demo_2"):
        folder = PEELING / demo
        recording, _ = read_recording(
            str(folder / "bag"), load_scene(folder / "scene.yaml"), warn=False
        )
        demos.append(demo_from_recording(recording, demo))
        segments = json.loads((folder / "labels.json").read_text())["segments"]
        strokes.append([(s["t_start"], s["t_end"]) for s in segments if s["label"] == "3"])
    learned = learn(demos, ControlSettings())

    def overlaps(x: tuple[float, float], y: tuple[float, float]) -> bool:
        return x[0] < y[1] and y[0] < x[1]

    for i, labelled in enumerate(strokes):
        forced = [
            (s.t_start, s.t_end) for s in learned.demo_segments(i) if "force" in s.modes.values()
        ]
        assert {s.reference for s in learned.demo_segments(i) if "force" in s.modes.values()} == {
            "end_effector"
        }
        assert all(any(overlaps(f, s) for s in labelled) for f in forced)
        covered = sum(any(overlaps(s, f) for f in forced) for s in labelled)
        assert covered / len(labelled) >= 0.9  # measured 18 of 18, 12 of 13
    without = learn(demos, ControlSettings(tool_frame=False))
    assert all("force" not in s.modes.values() for s in without.segmentation.segments)
