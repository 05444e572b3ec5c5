"""Ground truth of the kinesthetic grating simulator against its own tracks and wrench."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from interaction_segmenter.sim.kinesthetic import (
    AXES,
    BOWL,
    END_EFFECTOR,
    GRATER,
    TACTILE_TOPIC,
    WRENCH_TOPIC,
    KinestheticDemonstration,
    SimulatedKinesthetic,
    simulate_kinesthetic,
)


@pytest.fixture(scope="module")
def sim() -> SimulatedKinesthetic:
    return simulate_kinesthetic(5)


def in_frame(demo: KinestheticDemonstration, body: str, reference: str) -> np.ndarray:
    """Positions of `body` in `reference`'s frame at every frame."""
    truth = demo.truth
    b, r = truth.index(body), truth.index(reference)
    rotation = Rotation.from_quat(truth.quaternions[r])
    return rotation.inv().apply(truth.positions[b] - truth.positions[r])


def at_segment_phase(demo: KinestheticDemonstration, name: str, fraction: float) -> int:
    segment = next(s for s in demo.segments if s.name == name)
    t = segment.start + fraction * (segment.end - segment.start)
    return int(np.searchsorted(demo.truth.times, t))


def test_deterministic_per_seed(sim: SimulatedKinesthetic) -> None:
    again = simulate_kinesthetic(5)
    for mine, theirs in zip(sim.demonstrations, again.demonstrations, strict=True):
        np.testing.assert_array_equal(mine.truth.positions, theirs.truth.positions)
        np.testing.assert_array_equal(
            mine.streams[WRENCH_TOPIC].values, theirs.streams[WRENCH_TOPIC].values
        )
        assert mine.truth_dict() == theirs.truth_dict()


def test_segments_tile_each_demonstration(sim: SimulatedKinesthetic) -> None:
    assert len(sim.demonstrations) == sim.style.n_demonstrations
    durations = []
    for demo in sim.demonstrations:
        names = [s.name for s in demo.segments]
        assert names == ["reach_grater", "grate", "reach_bowl"]
        assert demo.segments[0].start == 0.0
        assert demo.segments[-1].end == pytest.approx(demo.truth.times[-1])
        for first, second in zip(demo.segments, demo.segments[1:], strict=False):
            assert first.end == second.start
        assert demo.boundaries == [demo.segments[0].end, demo.segments[1].end]
        assert [s.reference_object for s in demo.segments] == [GRATER, GRATER, BOWL]
        for segment in demo.segments:
            assert set(segment.variable_of_interest) == set(AXES)
        assert demo.segments[1].variable_of_interest["z"] == "force"
        durations.append([s.end - s.start for s in demo.segments])
    # Time-warped: segment durations differ between demonstrations.
    assert np.std(durations, axis=0).min() > 0.05


def test_objects_static_within_and_moved_between_demonstrations(sim: SimulatedKinesthetic) -> None:
    grater_positions = []
    for demo in sim.demonstrations:
        for body in (GRATER, BOWL):
            positions = demo.truth.positions[demo.truth.index(body)]
            assert np.ptp(positions, axis=0).max() == 0.0
        grater_positions.append(demo.truth.positions[demo.truth.index(GRATER), 0])
    assert np.std(grater_positions, axis=0)[:2].max() > 0.01


def test_variable_of_interest_is_what_is_consistent_across_demonstrations(
    sim: SimulatedKinesthetic,
) -> None:
    demos = sim.demonstrations
    # Mid-grating, aligned by segment phase: the stroke (x) is consistent in the grater's
    # frame but not in the world; the height (z) varies with the carrot, the force does not.
    x_grater, x_world, z_grater, force = [], [], [], []
    for demo in demos:
        frame = at_segment_phase(demo, "grate", 0.5)
        local = in_frame(demo, END_EFFECTOR, GRATER)[frame]
        x_grater.append(local[0])
        z_grater.append(local[2])
        x_world.append(demo.truth.positions[0, frame, 0])
        wrench = demo.streams[WRENCH_TOPIC]
        segment = demo.segments[1]
        inside = (wrench.stamps > segment.start + 0.5) & (wrench.stamps < segment.end - 0.3)
        force.append(-wrench.values[inside, 2].mean())  # pressing along the tool axis
    assert np.std(x_grater) < 0.003 < np.std(x_world)
    assert np.std(z_grater) > 0.01
    assert np.std(force) / np.mean(force) < 0.1
    assert np.mean(force) == pytest.approx(sim.style.normal_force_n, rel=0.15)
    # The reach to the bowl ends at the same place relative to the bowl.
    end_bowl = [in_frame(d, END_EFFECTOR, BOWL)[-1] for d in demos]
    end_world = [d.truth.positions[0, -1] for d in demos]
    assert np.std(end_bowl, axis=0)[:2].max() < 0.002 < np.std(end_world, axis=0)[:2].max()


def test_contact_only_during_grating(sim: SimulatedKinesthetic) -> None:
    for demo in sim.demonstrations:
        wrench, tactile = demo.streams[WRENCH_TOPIC], demo.streams[TACTILE_TOPIC]
        reach, grate, _ = demo.segments
        bound = 5 * (sim.style.wrench_noise_n + sim.style.wrench_bias_n)
        free = (wrench.stamps < reach.end - 0.05) | (wrench.stamps > grate.end + 0.3)
        assert np.linalg.norm(wrench.values[free, :3], axis=1).max() < bound
        # The four taxels add up to the normal force the wrench sensor sees.
        pressed = (tactile.stamps > grate.start + 0.5) & (tactile.stamps < grate.end - 0.3)
        normal = -np.interp(tactile.stamps[pressed], wrench.stamps, wrench.values[:, 2])
        total = tactile.values[pressed].sum(axis=1)
        assert np.median(np.abs(total - normal)) < 0.6
        assert tactile.values[~pressed & (tactile.stamps < reach.end)].max() < 0.2
        # During the grating the end effector stays on the grater: strokes within its length.
        local = in_frame(demo, END_EFFECTOR, GRATER)
        inside = (demo.truth.times > grate.start) & (demo.truth.times < grate.end)
        assert np.abs(local[inside, 0]).max() <= sim.style.stroke_length_m / 2 + 1e-9
        assert np.abs(local[inside, 1]).max() < 1e-9
