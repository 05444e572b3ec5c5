"""Ground truth of the kinesthetic simulator against its own trajectories and sensor streams."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from interaction_segmenter.sim.kinesthetic import (
    END_EFFECTOR,
    KinestheticDemonstration,
    SimulatedKinesthetic,
    kinesthetic_style,
    simulate_kinesthetic,
)


@pytest.fixture(scope="module")
def grating() -> SimulatedKinesthetic:
    return simulate_kinesthetic(5, kinesthetic_style("grating"))


@pytest.fixture(scope="module")
def stations() -> SimulatedKinesthetic:
    return simulate_kinesthetic(6, kinesthetic_style("stations", n_demonstrations=8))


@pytest.fixture(scope="module")
def wiping() -> SimulatedKinesthetic:
    return simulate_kinesthetic(7, kinesthetic_style("wiping"))


def in_frame(demo: KinestheticDemonstration, reference: str, t: float) -> np.ndarray:
    k = int(np.searchsorted(demo.times, t))
    if reference == "world":
        return demo.ee_positions[k]
    origin, quaternion = demo.object_poses[reference]
    return Rotation.from_quat(quaternion).inv().apply(demo.ee_positions[k] - origin)


def test_deterministic_per_seed(grating: SimulatedKinesthetic) -> None:
    again = simulate_kinesthetic(5, kinesthetic_style("grating"))
    for a, b in zip(grating.demonstrations, again.demonstrations, strict=True):
        np.testing.assert_array_equal(a.wrench.values, b.wrench.values)
        assert a.truth_dict() == b.truth_dict()


def test_sets_as_the_issue_asks(
    grating: SimulatedKinesthetic, wiping: SimulatedKinesthetic
) -> None:
    assert len(grating.demonstrations) >= 12
    assert len(wiping.demonstrations) == 3 and wiping.objects == ()
    durations = [d.duration for d in wiping.demonstrations]
    assert min(durations) >= 10.0 and max(durations) <= 16.5


def test_segments_tile_each_demonstration(grating: SimulatedKinesthetic) -> None:
    for demo in grating.demonstrations:
        assert demo.segments[0].start == 0.0
        assert demo.segments[-1].end == pytest.approx(demo.times[-1])
        for a, b in zip(demo.segments[:-1], demo.segments[1:], strict=True):
            assert a.end == b.start and a.start < a.end


def test_motion_repeats_in_the_segment_reference_frame_only(
    stations: SimulatedKinesthetic,
) -> None:
    """Just before a segment ends, the end effector is where it always is in the segment's own
    frame, and somewhere different every time in the other frames."""
    frames = ["world", *stations.objects]
    references = [s.reference for s in stations.demonstrations[0].segments]
    assert sum(a != b for a, b in itertools.pairwise(references)) >= 2
    for k, segment in enumerate(stations.demonstrations[0].segments):
        spread = {}
        for frame in frames:
            points = [
                in_frame(d, frame, d.segments[k].end - stations.style.blend_s)
                for d in stations.demonstrations
            ]
            spread[frame] = float(np.linalg.norm(np.std(points, axis=0)[:2]))
        own = spread.pop(segment.reference)
        assert own < 0.004, (segment.name, own)
        assert min(spread.values()) > 3 * own, (segment.name, spread)


def test_contact_force_only_in_contact_segments(grating: SimulatedKinesthetic) -> None:
    for demo in grating.demonstrations:
        normal = demo.force_world[:, 2]
        for segment in demo.segments:
            inside = (demo.times > segment.start + 0.1) & (demo.times < segment.end - 0.1)
            if segment.variable_of_interest["z"] == "force":
                assert normal[inside].min() > 0.8 * grating.style.normal_force_n
            else:
                assert np.abs(demo.force_world[inside]).max() < 1e-9


def test_contact_height_varies_while_the_force_repeats(grating: SimulatedKinesthetic) -> None:
    """The truth "z: force": across demonstrations the normal force is consistent, the height
    over the grater is not."""
    heights, forces = [], []
    for demo in grating.demonstrations:
        grate = next(s for s in demo.segments if s.variable_of_interest["z"] == "force")
        middle = 0.5 * (grate.start + grate.end)
        heights.append(in_frame(demo, "grater", middle)[2])
        forces.append(demo.normal_force_n)
    assert np.std(heights) / np.ptp(np.concatenate([[0.0], heights, [0.2]])) > 0.05
    assert np.std(forces) / np.mean(forces) < 0.06


def test_wrench_is_the_contact_force_in_the_sensor_frame(wiping: SimulatedKinesthetic) -> None:
    """Rotating the recorded wrench into the world with the end-effector orientation and removing
    its value at rest gives back the contact force, up to the sensor noise."""
    for demo in wiping.demonstrations:
        stamps, values = demo.wrench.stamps, demo.wrench.values
        fresh = np.ones(len(values), dtype=bool)
        fresh[1:] = (values[1:] != values[:-1]).any(axis=1)  # drop the stale repeats
        stamps, values = stamps[fresh], values[fresh]
        samples = demo.samples[END_EFFECTOR]
        rotations = Slerp(samples.stamps, Rotation.from_quat(samples.quaternions))(
            np.clip(stamps, samples.stamps[0], samples.stamps[-1])
        )
        at_rest = stamps < 0.3
        world = rotations.apply(values[:, :3] - np.median(values[at_rest, :3], axis=0))
        truth = np.stack([np.interp(stamps, demo.times, demo.force_world[:, i]) for i in range(3)])
        error = world - truth.T
        assert np.median(np.abs(error)) < 3 * wiping.style.wrench_noise_n


def test_wiping_sensor_rate_and_stale_stretches(wiping: SimulatedKinesthetic) -> None:
    for demo in wiping.demonstrations:
        rate = (len(demo.wrench.stamps) - 1) / (demo.wrench.stamps[-1] - demo.wrench.stamps[0])
        assert 78.0 <= rate <= 102.0
        repeated = (demo.wrench.values[1:] == demo.wrench.values[:-1]).all(axis=1)
        assert repeated.sum() >= 3
        resting = np.linalg.norm(demo.wrench.values[demo.wrench.stamps < 1.0, :3], axis=1)
        assert 0.5 < np.median(resting) < 5.0  # bias and tool weight: 1-4 N out of contact
