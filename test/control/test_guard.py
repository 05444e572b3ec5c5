"""The setpoint guard and the runtime behind it, without ROS.

A property test (hypothesis): any valid limits, any segment stiffness a file may hold, any
stream of inputs and clock readings -> every output finite, inside the clamps and within
max_rate * dt of the previous one (dt on the steady clock the guard was given). Then the fault
rows of issue 25 that need no DDS graph: out-of-range parameters (rows 1, 4, 5), a clock that
jumps (row 8), pose glitches and wrench spikes (rows 2, 10), a second run (row 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from interaction_segmenter.common.params import validate
from interaction_segmenter.control.guard import Limits, SetpointGuard
from interaction_segmenter.control.model_file import ControllerModel
from interaction_segmenter.control.node_settings import NODE_NAME, PARAMETERS
from interaction_segmenter.control.runtime import ControllerRuntime, RuntimeOptions
from interaction_segmenter.control.segmentation import Segment

AXES6 = ("x", "y", "z", "rx", "ry", "rz")
finite = st.floats(min_value=0.0, max_value=1e5, allow_nan=False, allow_infinity=False)
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def limits(draw: st.DrawFn) -> Limits:
    pairs = []
    for _ in range(2):
        a, b, c = sorted(draw(st.lists(finite, min_size=3, max_size=3)))
        pairs.append((a, b, c))
    rates = (
        draw(st.floats(min_value=1e-3, max_value=1e6)),
        draw(st.floats(min_value=1e-3, max_value=1e5)),
    )
    return Limits(
        (pairs[0][0], pairs[1][0]), (pairs[0][2], pairs[1][2]), rates, (pairs[0][1], pairs[1][1])
    )


def assert_guarded(limits_: Limits, outputs: list[np.ndarray], times: list[float]) -> None:
    low, high = limits_.per_axis(limits_.k_min), limits_.per_axis(limits_.k_max)
    rate = limits_.per_axis(limits_.max_rate)
    out = np.array(outputs)
    assert np.isfinite(out).all()
    assert (out >= low).all() and (out <= high).all()
    # dt the guard may use: the steady clock's advance beyond the latest reading so far
    latest = np.maximum.accumulate(np.array(times, dtype=np.float64))
    allowed = rate * np.maximum(np.diff(latest), 0.0)[:, None]
    step = np.abs(np.diff(out, axis=0))
    assert (step <= allowed * (1 + 1e-9) + 1e-9 * np.maximum(high, 1.0)).all()
    assert np.allclose(out[0], limits_.safe_stiffness)  # it starts at the safe stiffness


@settings(max_examples=300, deadline=None)
@given(
    limits(),
    st.lists(
        st.tuples(st.lists(anything, min_size=6, max_size=6), st.floats(0.0, 0.5)),
        min_size=2,
        max_size=60,
    ),
)
def test_guard_output_is_finite_clamped_and_rate_limited(
    limits_: Limits, stream: list[tuple[list[float], float]]
) -> None:
    guard = SetpointGuard(limits_)
    now, outputs, times = 100.0, [], []
    for proposal, dt in stream:
        now += dt
        result = guard.apply(np.array(proposal), now)
        if not np.isfinite(proposal).all():
            assert result.fault == "non-finite setpoint"
        outputs.append(result.stiffness)
        times.append(now)
    assert_guarded(limits_, outputs, times)


def tiny_model(stiffness: list[dict[str, float]], n: int = 40) -> ControllerModel:
    """A controller over a world-only reference: feature rows of a straight 1 m/s line."""
    from interaction_segmenter.control.learn import AlignmentFeatures
    from interaction_segmenter.control.settings import ControlSettings

    settings_ = ControlSettings(rate_hz=50.0, bias_window_s=0.1)
    times = np.arange(n) / 50.0
    bounds = np.linspace(0.0, times[-1], len(stiffness) + 1)
    segments = [
        Segment(
            float(bounds[i]), float(bounds[i + 1]), "world", dict.fromkeys(AXES6, "position"), k
        )
        for i, k in enumerate(stiffness)
    ]
    rows = np.stack([np.zeros(n), np.zeros(n), times, np.zeros(n), np.ones(n)], axis=1)
    return ControllerModel(
        settings=settings_,
        references=("world",),
        reference_demo="tiny",
        times=times,
        features=AlignmentFeatures((), np.zeros(5), np.ones(5)),
        reference_features=rows,
        segments=segments,
        stiffness_profile=np.ones((n, 6)),
        force_models=[],
    )


@settings(max_examples=120, deadline=None)
@given(
    limits(),
    st.lists(
        st.dictionaries(st.sampled_from(AXES6), finite, min_size=6, max_size=6),
        min_size=1,
        max_size=4,
    ),
    st.lists(
        st.tuples(
            st.sampled_from(["ee", "wrench", "update", "object"]),
            st.lists(anything, min_size=7, max_size=7),
            st.floats(-0.5, 0.5),  # clock readings may even go back
        ),
        min_size=5,
        max_size=120,
    ),
)
def test_runtime_setpoints_are_guarded_for_any_file_and_input_stream(
    limits_: Limits, stiffness: list[dict[str, float]], stream: list
) -> None:
    runtime = ControllerRuntime(
        tiny_model(stiffness), limits_, options=RuntimeOptions(compliance_frame="world")
    )
    now, latest, outputs, times = 10.0, 10.0, [], []
    for kind, values, dt in stream:
        now += dt
        if kind == "ee":
            runtime.on_end_effector(now, np.array(values[:3]), np.array(values[3:]))
        elif kind == "wrench":
            runtime.on_wrench(now, np.array(values[:6]))
        elif kind == "object":
            runtime.on_object("none", now, np.array(values[:3]), np.array(values[3:]))
        else:
            outputs.append(runtime.update(now).setpoint.stiffness)
            latest = max(latest, now)
            times.append(now)
    if len(outputs) >= 2:
        assert_guarded(limits_, outputs, times)


# --- parameters (rows 1, 4, 5): refused at start with one line -------------------------


@pytest.mark.parametrize(
    "name, value",
    [
        ("max_rate_translation", math.inf),
        ("max_rate_rotation", math.nan),
        ("k_max_translation", math.inf),
        ("k_max_rotation", 1e9),
        ("stale_timeout_s", math.inf),
        ("safe_stiffness_translation", -1.0),
        ("rate_hz", 0.0),
        ("bridge_timeout_s", math.nan),
    ],
)
def test_non_finite_or_out_of_bounds_parameters_are_refused(name: str, value: float) -> None:
    from interaction_segmenter.common.params import ParameterError

    with pytest.raises(ParameterError, match=name) as error:
        validate(NODE_NAME, PARAMETERS, {name: value})
    assert "\n" not in str(error.value)


def test_limits_refuse_non_finite_values() -> None:
    with pytest.raises(ValueError, match="finite"):
        Limits((50.0, 5.0), (math.inf, 60.0), (2000.0, 100.0), (300.0, 20.0))
    with pytest.raises(ValueError, match="finite"):
        Limits((50.0, 5.0), (1500.0, 60.0), (math.inf, 100.0), (300.0, 20.0))


# --- the clock (row 8) ----------------------------------------------------------------


LIMITS = Limits((50.0, 5.0), (1500.0, 60.0), (2000.0, 100.0), (300.0, 20.0))


def test_a_clock_jump_forward_cannot_open_the_ramp_on_a_steady_clock() -> None:
    """The guard ramps by the steady time it is given; the runtime runs on time.monotonic()
    (a wall clock step is invisible to it). A jump of the clock it is given back holds the
    output (counted), it never releases a step."""
    guard = SetpointGuard(LIMITS)
    target = np.array([1500.0] * 3 + [60.0] * 3)
    out = [guard.apply(target, 0.0).stiffness]
    out.append(guard.apply(target, 0.01).stiffness)
    assert np.allclose(out[-1][:3], 300.0 + 2000.0 * 0.01)
    out.append(guard.apply(target, -10.0).stiffness)  # back 10 s: held
    assert np.allclose(out[-1], out[-2]) and guard.counts["guard_clock_back"] == 1
    out.append(guard.apply(target, 0.02).stiffness)  # and on from the latest reading
    assert np.allclose(out[-1][:3], 300.0 + 2000.0 * 0.02)


# --- inputs: glitches, spikes, a second run (rows 2, 3, 10) ---------------------------


def drive(runtime: ControllerRuntime, seconds: float, glitch=None, spike=None, t0=0.0):
    """1 m/s along y (as the tiny model's reference), poses and wrench at 100 Hz, updates at
    100 Hz; `glitch` (start, end, offset) adds to the pose, `spike` (start, end) a 1e12 N
    wrench. Returns (times, progress)."""
    out = []
    for i in range(round(seconds * 100)):
        t = t0 + i / 100
        position = np.array([0.0, t - t0, 0.0])
        if glitch and glitch[0] <= t < glitch[1]:
            position = position + glitch[2]
        runtime.on_end_effector(t, position, np.array([0.0, 0.0, 0.0, 1.0]))
        wrench = np.array([0.0, 0.0, 0.1 * (i % 3), 0.0, 0.0, 0.0])
        if spike and spike[0] <= t < spike[1]:
            wrench[2] = 1e12
        runtime.on_wrench(t, wrench)
        out.append((t, runtime.update(t).progress))
    return out


def test_a_pose_glitch_is_dropped_and_counted() -> None:
    runtime = ControllerRuntime(
        tiny_model([dict.fromkeys(AXES6, 500.0)], n=200),
        LIMITS,
        0.2,
        RuntimeOptions(compliance_frame="world"),
    )
    drive(runtime, 1.0, glitch=(0.5, 0.53, np.array([0.0, 0.1, 0.0])))
    assert runtime.pose_gate.counts["pose_glitches"] == 3
    assert runtime.pose_gate.counts["pose_reanchored"] == 0


def test_a_wrench_spike_is_dropped_and_counted() -> None:
    runtime = ControllerRuntime(
        tiny_model([dict.fromkeys(AXES6, 500.0)], n=200),
        LIMITS,
        0.2,
        RuntimeOptions(compliance_frame="world"),
    )
    drive(runtime, 1.0, spike=(0.5, 0.53))
    assert runtime.wrench_gate.counts["wrench_out_of_range"] == 3


def test_a_body_that_really_moved_is_followed_after_the_reanchor_time() -> None:
    runtime = ControllerRuntime(
        tiny_model([dict.fromkeys(AXES6, 500.0)], n=200),
        LIMITS,
        0.2,
        RuntimeOptions(compliance_frame="world"),
    )
    drive(runtime, 1.0, glitch=(0.5, 2.0, np.array([0.8, 0.0, 0.0])))
    assert runtime.pose_gate.counts["pose_reanchored"] == 1
    assert runtime.ee is not None and abs(runtime.ee[1][0] - 0.8) < 1e-9


def test_a_second_run_after_a_stale_pause_starts_from_the_beginning() -> None:
    model = tiny_model([dict.fromkeys(AXES6, 500.0)] * 2, n=200)
    runtime = ControllerRuntime(
        model, LIMITS, 0.2, RuntimeOptions(compliance_frame="world", auto_reset_s=2.0)
    )
    first = drive(runtime, 3.0)
    assert first[-1][1] >= 140
    second = drive(runtime, 1.0, t0=10.0)  # 7 s without any input, then the same task again
    assert runtime.counts["auto_resets"] == 1
    assert second[30][1] < 60  # back near the start, not stuck at the end
    runtime.reset()  # what ~/reset does
    assert runtime.tracker.progress == 0 and runtime.bias is None
