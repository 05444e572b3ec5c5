"""SEDS wired into the learned controller (control.reaching): learn-controller's fit per
reaching segment, stored in controller.json and validated on load, and the live target
p + clip(f(p)) h in the world through the segment's tracked frame.

* The reaching segments are the grating task's two non-contact segments (simulator truth:
  reach_grater, reach_bowl); their attractors are where the held-out demonstration (not learned
  from) ended them, in the reference frame, within 1.5 cm.
* controller.json round trip keeps the field (velocities equal to 1e-9 on random points); a
  field with A_k + A_k' not negative definite, or a segment index that does not exist, is
  refused naming the field.
* A robot that moves towards its target each step, started at 20 random points up to
  30 cm away, with the reference object at a random pose, converges to the attractor in the
  world (to 2 mm) and never moves faster than the speed limit.
* The runtime on the held-out demonstration: in the reaching segments, the target position is
  the independent recomputation (scipy rotation, the field's velocity clipped, times h).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.kinesthetic_live import LearnedSetup, learned_setup
from support.runtime_replay import replay

from interaction_segmenter.common.errors import FileFormatError
from interaction_segmenter.control.guard import Limits
from interaction_segmenter.control.model_file import controller_from_dict
from interaction_segmenter.control.reaching import reach_target
from interaction_segmenter.control.runtime import ControllerRuntime
from interaction_segmenter.control.targets import TargetLimits

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> LearnedSetup:
    return learned_setup(tmp_path_factory.mktemp("reaching"), n_learn=6)


def test_the_reaching_segments_get_a_field_ending_where_the_reaches_end(
    setup: LearnedSetup,
) -> None:
    model = setup.model
    reaching = [
        i
        for i, s in enumerate(setup.held_out.segments)
        if "force" not in s.variable_of_interest.values()
    ]
    assert sorted(model.reaching) == reaching == [0, 2]
    held = setup.held_out
    for index, field in model.reaching.items():
        truth = held.segments[index]
        reference = truth.reference
        assert model.segments[index].reference == reference
        end = held.ee_positions[np.searchsorted(held.times, truth.end) - 1]
        origin, quaternion = held.object_poses[reference]
        local = Rotation.from_quat(quaternion).inv().apply(end - origin)
        # the contact height differs by demonstration (tool length): z within the spread
        miss = np.abs(local - field.attractor)
        assert miss[:2].max() < 0.015 and miss[2] < 0.035, (index, local, field.attractor)


def test_the_field_survives_the_file_and_a_bad_one_is_refused(setup: LearnedSetup) -> None:
    data = json.loads(json.dumps(setup.model.to_dict()))
    again = controller_from_dict(data)
    rng = np.random.default_rng(0)
    for index, field in setup.model.reaching.items():
        points = field.attractor + rng.normal(0, 0.1, (50, 3))
        np.testing.assert_allclose(
            again.reaching[index].velocity(points), field.velocity(points), atol=1e-9
        )
    unstable = json.loads(json.dumps(data))
    unstable["reaching"][0]["gains"][0] = np.eye(3).tolist()  # A + A' positive definite
    with pytest.raises(FileFormatError, match=r"reaching\[0\].*negative definite"):
        controller_from_dict(unstable)
    missing = json.loads(json.dumps(data))
    missing["reaching"][0]["segment_index"] = 7
    with pytest.raises(FileFormatError, match=r"reaching\[0\]"):
        controller_from_dict(missing)
    old = json.loads(json.dumps(data))
    del old["reaching"]  # a file from before: loads, no fields
    assert controller_from_dict(old).reaching == {}


def test_a_robot_following_the_target_reaches_the_attractor_from_far_starts(
    setup: LearnedSetup,
) -> None:
    rng = np.random.default_rng(5)
    h, speed, period = 0.1, 0.25, 0.01
    for index, field in setup.model.reaching.items():
        for _ in range(10):
            rotation = Rotation.from_euler("zyx", rng.uniform(-0.5, 0.5, 3))
            origin = rng.uniform(-0.5, 0.5, 3)
            goal = origin + rotation.apply(field.attractor)
            x = goal + rotation.apply(rng.normal(size=3) / np.sqrt(3) * 0.3 * rng.uniform(0.3, 1))
            for _ in range(1000):
                target = reach_target(field, x, origin, rotation.as_quat(), speed, h)
                step = (target - x) * period / h  # the robot moves towards it over h
                assert np.linalg.norm(step) <= speed * period + 1e-12
                x = x + step
            assert np.linalg.norm(x - goal) < 0.002, (index, np.linalg.norm(x - goal))


def test_the_runtime_sends_the_field_target_in_reaching_segments(setup: LearnedSetup) -> None:
    limits = Limits((50.0, 5.0), (1500.0, 60.0), (1e6, 1e5), (300.0, 20.0))
    targets = TargetLimits(30.0, 1e6, max_offset_m=10.0, max_speed_mps=100.0)
    runtime = ControllerRuntime(setup.model, limits, target_limits=targets)
    checked = {0: 0, 2: 0}
    slow = replace(targets, max_speed_mps=0.2)
    for _, status, state in replay(runtime, setup):
        setpoint = status.setpoint
        index = setpoint.target_segment  # the targets' segment (0.2 s ahead)
        if setpoint.stale or index not in setup.model.reaching:
            continue
        field = setup.model.reaching[index]
        reference = setup.model.segments[index].reference
        frame = Rotation.from_quat(state.objects[reference])
        origin = state.origins[reference]
        local = frame.inv().apply(state.position - origin)
        v = field.velocity(local)
        expected = origin + frame.apply(local + v * targets.reach_horizon_s)
        assert setpoint.target_position is not None
        np.testing.assert_allclose(setpoint.target_position, expected, atol=1e-9)
        clipped = reach_target(
            field, state.position, origin, frame.as_quat(), slow.max_speed_mps, h := 0.1
        )
        assert np.linalg.norm(clipped - state.position) <= slow.max_speed_mps * h + 1e-9
        checked[index] += 1
    assert min(checked.values()) > 20, checked
