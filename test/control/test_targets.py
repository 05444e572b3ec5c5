"""The target wrench and target pose (control.targets), without ROS.

* The guards, by property (hypothesis): any proposal (NaN, huge, malformed) and any clock ->
  finite, the force's norm within the rated maximum, changes within rate * dt, zero at once when
  safe; the target position within max_offset of the measured one, moving at most speed * dt.
* The runtime on a held-out grating demonstration (samples fed on their own clock as the node
  does): in the grate segment the target wrench is, to rounding, -GMR(surface speed) along the
  grater's z rotated into the end effector's frame (the rotation by scipy, the speed from the
  runtime's own velocity: an independent recomputation); its size is the held-out
  demonstration's own pressing force (simulator truth, a demonstration not learned from) to
  within the learned spread; outside contact it is zero; the target position is the reference
  path at the demonstrated pace in the segment 0.2 s ahead, in its tracked frame, and the path
  ends where the held-out demonstration ended.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation
from support.kinesthetic_live import LearnedSetup, learned_setup
from support.runtime_replay import replay

from interaction_segmenter.control.force_model import surface_speed
from interaction_segmenter.control.guard import Limits
from interaction_segmenter.control.runtime import ControllerRuntime
from interaction_segmenter.control.targets import PoseGuard, TargetLimits, WrenchGuard

anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
LIMITS = TargetLimits(max_force_n=20.0, max_force_rate=50.0, max_offset_m=0.03, max_speed_mps=0.2)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.none(), st.lists(anything, min_size=3, max_size=3)),
            st.floats(min_value=0.0, max_value=0.5),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_the_wrench_guard_keeps_every_output_finite_rated_and_ramped(
    stream: list[tuple[list[float] | None, float]],
) -> None:
    guard = WrenchGuard(LIMITS)
    now, previous = 0.0, np.zeros(3)
    first = True
    for proposal, dt in stream:
        now += dt
        out, fault = guard.apply(None if proposal is None else np.array(proposal), now)
        assert out.shape == (6,) and np.isfinite(out).all() and (out[3:] == 0).all()
        force = out[:3]
        assert np.linalg.norm(force) <= LIMITS.max_force_n + 1e-9
        bad = proposal is not None and not np.isfinite(proposal).all()
        if proposal is None or bad:
            assert (force == 0).all() and (fault is not None) == bad
        else:
            step = 0.0 if first else dt
            assert np.linalg.norm(force - previous) <= LIMITS.max_force_rate * step + 1e-9
        previous, first = force, False


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.one_of(st.none(), st.lists(anything, min_size=3, max_size=3)),
            st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=3, max_size=3),
            st.floats(min_value=0.0, max_value=0.5),
        ),
        min_size=1,
        max_size=40,
    )
)
def test_the_pose_guard_keeps_the_target_near_the_robot_and_slow(
    stream: list[tuple[list[float] | None, list[float], float]],
) -> None:
    guard = PoseGuard(LIMITS)
    now = 0.0
    previous = None
    for proposal, measured, dt in stream:
        now += dt
        m = np.array(measured)
        out, fault = guard.apply(None if proposal is None else np.array(proposal), m, now)
        assert out is not None and np.isfinite(out).all()
        assert np.linalg.norm(out - m) <= LIMITS.max_offset_m + 1e-9
        bad = proposal is not None and not np.isfinite(proposal).all()
        if proposal is None or bad:
            assert np.array_equal(out, m) and (fault is not None) == bad
        elif previous is not None:
            # moved at most speed * dt from the previous target, unless the offset clamp
            # (the robot moved) pulled it along
            moved = np.linalg.norm(out - previous)
            pulled = np.linalg.norm(previous - m) > LIMITS.max_offset_m - LIMITS.max_speed_mps * dt
            assert moved <= LIMITS.max_speed_mps * dt + 1e-9 or pulled
        previous = out


def test_the_target_limits_refuse_nonsense() -> None:
    for field in ("max_force_n", "max_force_rate", "max_offset_m", "max_speed_mps"):
        for value in (0.0, -1.0, math.inf, math.nan):
            with pytest.raises(ValueError, match=field):
                TargetLimits(**{field: value})


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory) -> LearnedSetup:
    return learned_setup(tmp_path_factory.mktemp("targets"), n_learn=6, reaching=False)


def test_the_target_wrench_is_the_gmr_of_the_force_model_in_the_end_effector_frame(
    setup: LearnedSetup,
) -> None:
    limits = Limits((50.0, 5.0), (1500.0, 60.0), (1e6, 1e5), (300.0, 20.0))
    runtime = ControllerRuntime(setup.model, limits, target_limits=TargetLimits(30.0, 1e6))
    statuses = replay(runtime, setup)
    grate = [
        i for i, s in enumerate(setup.model.segments) if "force" in s.modes.values()
    ]  # the contact segment
    assert len(grate) == 1
    index = grate[0]
    model = runtime.force_models[index]
    checked, sizes = 0, []
    for _, status, state in statuses:
        setpoint = status.setpoint
        if setpoint.stale:
            assert (setpoint.wrench == 0).all()
            continue
        if setpoint.target_segment != index:  # the targets lead the progress by 0.2 s
            assert np.abs(setpoint.wrench).max() < 1e-9
            continue
        # recompute: the runtime's velocity into the grater frame, the GMR, back to the ee
        grater = Rotation.from_quat(state.objects["grater"])
        ee = Rotation.from_quat(state.ee)
        speed = float(surface_speed(grater.inv().apply(state.velocity), 2))
        expected = (ee.inv() * grater).apply([0.0, 0.0, -model.regressions["z"].predict(speed)[0]])
        np.testing.assert_allclose(setpoint.wrench[:3], expected, atol=1e-9)
        sizes.append(np.linalg.norm(expected))
        checked += 1
    assert checked > 100
    # the held-out demonstration pressed with its own normal force: the target is that, within
    # the spread of the learned demonstrations' forces (0.3 N) plus the ripple (0.3 N)
    middle = np.median(sizes)
    truth = setup.held_out.normal_force_n
    assert abs(middle - truth) < 1.0, (middle, truth)
    print(f"\nmedian target force {middle:.2f} N, held-out demonstration pressed {truth:.2f} N")


def test_the_target_position_follows_the_path_at_the_demonstrated_pace_in_the_tracked_frame(
    setup: LearnedSetup,
) -> None:
    limits = Limits((50.0, 5.0), (1500.0, 60.0), (1e6, 1e5), (300.0, 20.0))
    target_limits = TargetLimits(30.0, 1e6, max_offset_m=10.0, max_speed_mps=100.0)
    runtime = ControllerRuntime(setup.model, limits, target_limits=target_limits)
    path = setup.model.reference_path
    assert path is not None
    times, rate = setup.model.times, setup.model.settings.rate_hz
    ahead = round(target_limits.path_lookahead_s * rate)
    checked, tracked = 0, (-1, 0.0)
    for t, status, state in replay(runtime, setup):
        setpoint = status.setpoint
        if setpoint.stale:
            continue
        # the targets' segment: the one 0.2 s ahead of the progress; the path at the
        # demonstrated pace from when the tracker entered it (its first frame until then)
        index = setpoint.target_segment
        frame_ahead = min(status.progress + ahead, len(times) - 1)
        assert setup.model.segment_at(float(times[frame_ahead])) == index
        if tracked[0] != setpoint.segment_index:
            tracked = (setpoint.segment_index, t)
        segment = setup.model.segments[index]
        first = int(np.searchsorted(times, segment.t_start))
        last = int(np.searchsorted(times, segment.t_end, side="right")) - 1
        since = tracked[1] if tracked[0] == index else t
        at = int(np.clip(first + round((t - since) * rate), first, last))
        frame = Rotation.from_quat(state.objects[segment.reference])
        origin = state.origins[segment.reference]
        goal = path[at].copy()
        if segment.modes["z"] == "force":  # the measured height there
            goal[2] = frame.inv().apply(state.position - origin)[2]
        assert setpoint.target_position is not None
        np.testing.assert_allclose(setpoint.target_position, origin + frame.apply(goal), atol=1e-9)
        checked += 1
    assert checked > 500
    # the path ends where the held-out demonstration ended its reach into the bowl (simulator
    # truth; a demonstration not learned from), within the tool-length spread
    bowl, quaternion = setup.held_out.object_poses["bowl"]
    end = Rotation.from_quat(quaternion).inv().apply(setup.held_out.ee_positions[-1] - bowl)
    assert np.linalg.norm(end[:2] - path[-1, :2]) < 0.01
    assert abs(end[2] - path[-1, 2]) < 0.035


def test_a_stale_input_makes_the_targets_safe(setup: LearnedSetup, tmp_path: Path) -> None:
    limits = Limits((50.0, 5.0), (1500.0, 60.0), (1e6, 1e5), (300.0, 20.0))
    runtime = ControllerRuntime(setup.model, limits)
    statuses = replay(runtime, setup)
    t = statuses[-1][0]
    later = runtime.update(t + 1.0)  # no input for 1 s: stale
    assert later.setpoint.stale
    assert (later.setpoint.wrench == 0).all()
    assert runtime.ee is not None and later.setpoint.target_position is not None
    np.testing.assert_array_equal(later.setpoint.target_position, runtime.ee[1])
