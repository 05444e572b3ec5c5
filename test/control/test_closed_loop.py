"""The closed loop (control.closed_loop over sim.closed_loop): the runtime and its guards drive a
simulated compliant robot grating a vegetable.

* The physics against closed forms: free of contact the impedance law settles at its target;
  pressed on the grater with a target wrench and the target on the measured position, the
  contact force settles at minus the target wrench (FZI's equilibrium).
* Held-out task instances (grater pose, start drawn by seeds not used to learn; the vegetable
  2 cm shorter and 2 cm longer than the nominal): the learned controller succeeds on both with
  its peak contact force below the rated target force; stiff position control along the same
  path fails on both, for the physical reasons (the shorter vegetable never touches the grater,
  the longer one is pressed beyond the band).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from support.grating_controller import learned_grating_controller

from interaction_segmenter.control.closed_loop import (
    BAND,
    GRATE_MIN_N,
    NOMINAL_LENGTH_M,
    run_episode,
    score,
    stroke_distance,
)
from interaction_segmenter.control.targets import TargetLimits
from interaction_segmenter.sim.closed_loop import GratingTask, ImpedanceRobot, draw_task
from interaction_segmenter.sim.kinesthetic import PLACEMENT

pytestmark = pytest.mark.slow


def flat_task(length: float, start_z: float) -> GratingTask:
    down = Rotation.from_euler("x", np.pi).as_quat()
    return GratingTask(
        np.zeros(3), np.array([0, 0, 0, 1.0]), np.ones(3), np.array([0, 0, 0, 1.0]),
        length, 0.0, np.array([0.0, 0.0, start_z]), down,
    )  # fmt: skip


def test_the_impedance_law_settles_at_its_target_free_of_contact() -> None:
    robot = ImpedanceRobot(flat_task(0.05, 0.3))
    target = np.array([0.1, -0.05, 0.25])
    for _ in range(5000):
        state = robot.step(np.array([800.0, 400.0, 1200.0, 0, 0, 0]), target, np.zeros(6))
    np.testing.assert_allclose(state.position, target, atol=1e-6)
    assert state.normal_force == 0.0


def test_pressing_with_a_target_wrench_settles_at_minus_the_wrench() -> None:
    robot = ImpedanceRobot(flat_task(0.05, 0.06))  # tip 1 cm above the grater
    wrench = np.array([0.0, 0.0, 8.0, 0, 0, 0])  # end-effector z points down: press 8 N
    for _ in range(5000):
        state = robot.step(np.array([1000.0, 1000.0, 100.0, 0, 0, 0]), robot.state.position, wrench)
    assert state.normal_force == pytest.approx(8.0, abs=1e-3)
    np.testing.assert_allclose(state.contact_force, [0.0, 0.0, 8.0], atol=1e-3)


@pytest.fixture(scope="module")
def controller() -> tuple:
    return learned_grating_controller(31, 6)


@pytest.mark.parametrize("offset_m", [-0.02, 0.02])
def test_the_learned_controller_grates_where_position_control_fails(
    controller: tuple, offset_m: float
) -> None:
    model, force_n = controller
    task = draw_task(
        np.random.default_rng(777),
        np.asarray(PLACEMENT["grater"]),
        np.asarray(PLACEMENT["bowl"]),
        NOMINAL_LENGTH_M,
    )
    task = replace(task, vegetable_length=NOMINAL_LENGTH_M + offset_m)
    band = (BAND[0] * force_n, BAND[1] * force_n)
    required = stroke_distance(model)
    learned = score(run_episode(model, task, "learned", seed=1), required, band, GRATE_MIN_N)
    stiff = score(run_episode(model, task, "position", seed=1), required, band, GRATE_MIN_N)
    print(f"\noffset {offset_m}: learned {learned}\nposition {stiff}")
    assert learned.success
    assert learned.peak_force_n <= TargetLimits().max_force_n
    assert learned.target_force_peak_n <= TargetLimits().max_force_n
    assert not stiff.success
    if offset_m < 0:  # shorter than demonstrated: the replayed path never reaches the grater
        assert stiff.peak_force_n < GRATE_MIN_N
    else:  # longer: pressed through the band
        assert stiff.peak_force_n > band[1]
