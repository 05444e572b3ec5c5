"""controller.json is checked before anything is allocated or run (issue 25, rows 11-14), the
wrench frame is voted, not latched (row 9), and the stiffness leaves in the compliance frame
(issue 22): R K R^T against an independent construction."""

from __future__ import annotations

import copy
import dataclasses
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.kinesthetic_live import learned_setup

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.control.frames import relative_rotation, rotate_stiffness
from interaction_segmenter.control.inputs import FrameVote
from interaction_segmenter.control.model_file import (
    controller_from_dict,
    load_controller,
    scene_mismatch,
)
from interaction_segmenter.sim.kinesthetic import kinesthetic_style, simulate_kinesthetic


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Any]:
    setup = learned_setup(tmp_path_factory.mktemp("learned"), n_learn=3)
    return json.loads(Path(setup.controller_file).read_text()), setup


def test_the_written_file_loads_and_names_its_scene(learned: tuple[dict[str, Any], Any]) -> None:
    data, setup = learned
    model = controller_from_dict(copy.deepcopy(data))
    assert model.scene is not None and model.scene["objects"] == sorted(setup.sim.objects)
    assert scene_mismatch(model, setup.sim.scene) == ([], [])


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["segments"].reverse(), "before segment"),  # row 11: out of order
        (lambda d: d["segments"][0].update(t_start=d["segments"][0]["t_end"] + 1), "t_start"),
        (lambda d: d["time_base"].update(n_frames=10**9), "n_frames"),  # row 12
        (lambda d: d["time_base"].update(n_frames=10**12), "n_frames"),
        (lambda d: d["time_base"].update(n_frames=1.5), "n_frames"),
        (lambda d: d["segments"][0]["stiffness"].update(x=-500.0), "stiffness"),  # row 13
        (lambda d: d["segments"][0]["stiffness"].update(y=1e9), "stiffness"),
        (lambda d: d["segments"][0]["stiffness"].update(z=0.0), "stiffness"),
        (lambda d: d["segments"][0].update(t_end=float("nan")), "finite"),
        (lambda d: d["settings"].update(rate_hz=float("inf")), "rate_hz"),
        (lambda d: d["time_base"].update(rate_hz=d["time_base"]["rate_hz"] * 2), "rate_hz"),
        (lambda d: d.update(scene="grater"), "scene"),
    ],
)
def test_a_damaged_file_is_refused_with_the_field(
    learned: tuple[dict[str, Any], Any], edit: Any, message: str
) -> None:
    data = copy.deepcopy(learned[0])
    edit(data)
    start = time.perf_counter()
    with pytest.raises(FileFormatError, match=message) as error:
        controller_from_dict(data, "c.json")
    assert time.perf_counter() - start < 5.0  # refused before allocating 1e9 rows
    assert str(error.value).startswith("c.json") and "\n" not in str(error.value)


def test_a_controller_learned_for_another_scene_is_refused(
    learned: tuple[dict[str, Any], Any], tmp_path: Path
) -> None:
    """Row 14: a wiping controller (no objects) in the grating scene."""
    _, setup = learned
    wiping = simulate_kinesthetic(3, kinesthetic_style("wiping", n_demonstrations=3))
    model = load_controller(setup.controller_file)
    errors, _ = scene_mismatch(model, wiping.scene)
    assert any("objects" in e for e in errors)
    # the same bodies on other topics: a warning only
    scene = setup.sim.scene
    moved = dataclasses.replace(
        scene, body_topics={**scene.body_topics, "grater": "/driver/grater/pose"}
    )
    errors, warnings = scene_mismatch(model, moved)
    assert errors == [] and any("/driver/grater/pose" in w for w in warnings)


def test_the_wrench_frame_is_the_majority_of_the_first_window_not_the_first_message() -> None:
    vote = FrameVote("", window_s=1.0)
    frames = ["tool0"] + ["ft_sensor"] * 80 + ["tool0"] * 5
    decided = [vote.frame(i * 0.0125, f) for i, f in enumerate(frames)]
    assert decided[0] == ("tool0", False)  # provisional: 1 of 1
    assert decided[1] == (None, False)  # a tie holds back
    assert all(d == ("ft_sensor", False) for d in decided[2:80])
    assert decided[-1] == ("ft_sensor", True) and vote.decided == "ft_sensor"
    tie = FrameVote("", window_s=0.1)
    for i, f in enumerate(["a", "b"] * 5):
        tie.frame(i * 0.02, f)
    assert tie.decided is None and "no majority" in tie.note
    assert FrameVote("ft", window_s=1.0).frame(0.0, "tool0") == ("ft", True)


def test_stiffness_in_the_compliance_frame_is_r_k_rt() -> None:
    """Against a brute-force construction: the stiffness as a quadratic form. Energy of a
    displacement d given in the compliance frame: 1/2 d^T K' d must equal 1/2 e^T K e, e the
    same displacement in the reference frame."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        reference = Rotation.random(random_state=rng)
        compliance = Rotation.random(random_state=rng)
        k = rng.uniform(50, 1500, 6)
        rotation = relative_rotation(reference.as_quat(), compliance.as_quat())
        diagonal, loss = rotate_stiffness(k, rotation)
        for _ in range(5):
            d = rng.normal(size=3)
            e = (reference.inv() * compliance).apply(d)  # compliance-frame vector in o
            full = rotation @ np.diag(k[:3]) @ rotation.T
            assert d @ full @ d == pytest.approx(e @ np.diag(k[:3]) @ e, rel=1e-9)
        assert np.isclose(diagonal[:3].sum(), k[:3].sum())  # the trace is kept
        assert (diagonal >= k.min() - 1e-9).all() and (diagonal <= k.max() + 1e-9).all()
        assert 0.0 <= loss < 1.0
    turn = Rotation.from_euler("z", 90, degrees=True)
    diagonal, loss = rotate_stiffness(
        np.array([100.0, 200.0, 300.0, 1.0, 2.0, 3.0]),
        relative_rotation(np.array([0.0, 0, 0, 1]), turn.as_quat()),
    )
    assert np.allclose(diagonal, [200, 100, 300, 2, 1, 3], atol=1e-9) and loss < 1e-12
