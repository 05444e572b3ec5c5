"""The criterion without task priors: the consistency gate against its closed form, force vs
position decided both ways by which repeats across demonstrations, and the reference frame
unchanged by any rotation of an object's frame."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.control.criterion import variance_criterion
from interaction_segmenter.control.learn import evidence_of
from interaction_segmenter.control.parameters import VARIABLE_INDEX, VARIABLES
from interaction_segmenter.control.segmentation import SIGNIFICANCE, consistent, segment
from interaction_segmenter.control.settings import ControlSettings

RATE = 50.0


def test_consistent_is_the_mean_beyond_three_spreads() -> None:
    rng = np.random.default_rng(1)
    mean = rng.normal(0.0, 5.0, 400)
    var = rng.uniform(0.0, 4.0, 400)
    noise = 0.3
    expected = [abs(m) > SIGNIFICANCE * np.sqrt(v + noise) for m, v in zip(mean, var, strict=True)]
    assert consistent(mean, var, noise).tolist() == expected


def pressing_demos(
    rng: np.random.Generator, height_spread: float, force_spread: float, n_demos: int = 10
) -> tuple[np.ndarray, float, float]:
    """(N, T, 1, V) world-frame parameters: descend 20 cm, press along z (10 N) while stroking
    5 cm along x for 4 s, lift; the contact height and the force level differ per demo."""
    t = np.arange(0.0, 10.0, 1.0 / RATE)
    contact = (t >= 3.0) & (t < 7.0)
    out = np.zeros((n_demos, len(t), 1, len(VARIABLES)))
    for d in range(n_demos):
        height = rng.normal(0.0, height_spread)
        level = 10.0 + rng.normal(0.0, force_spread)
        descend = np.clip((t - 1.0) / 2.0, 0.0, 1.0)
        lift = np.clip((t - 7.0) / 2.0, 0.0, 1.0)
        z = height + 0.20 * (1.0 - descend) + 0.20 * lift
        x = np.where(contact, 0.025 * (1.0 - np.cos(2 * np.pi * (t - 3.0) / 1.0)), 0.0)
        rise = np.clip((t - 2.9) / 0.2, 0.0, 1.0) * np.clip((7.1 - t) / 0.2, 0.0, 1.0)
        fz = level * rise + rng.normal(0.0, 0.1, len(t))
        out[d, :, 0, VARIABLE_INDEX["Px"]] = x + rng.normal(0.0, 1e-4, len(t))
        out[d, :, 0, VARIABLE_INDEX["Pz"]] = z + rng.normal(0.0, 1e-4, len(t))
        out[d, :, 0, VARIABLE_INDEX["Fz"]] = fz
        out[d, :, 0, VARIABLE_INDEX["Vx"]] = np.gradient(x) * RATE
        out[d, :, 0, VARIABLE_INDEX["Vz"]] = np.gradient(z) * RATE
    return out, 0.1**2, (1e-4 * RATE) ** 2


def learned_z_modes(aligned: np.ndarray, force_noise: float, velocity_noise: float) -> list[str]:
    settings = ControlSettings()
    criterion = variance_criterion(aligned, settings.frames(settings.variance_window_s))
    result = segment(
        np.arange(aligned.shape[1]) / RATE,
        criterion.criterion,
        ("world",),
        evidence_of(aligned, criterion, (force_noise, velocity_noise), settings),
        reference_window=settings.frames(1.0),
        mode_window=settings.frames(1.0),
        merge_tolerance_s=0.3,
        min_segment_s=1.0,
        extensions=(),
    )
    return [s.modes["z"] for s in result.segments]


def test_force_where_the_height_differs_and_the_force_repeats() -> None:
    aligned, fn, vn = pressing_demos(np.random.default_rng(2), 0.02, 0.8)
    assert learned_z_modes(aligned, fn, vn) == ["position", "force", "position"]


def test_position_where_the_force_differs_and_the_height_repeats() -> None:
    aligned, fn, vn = pressing_demos(np.random.default_rng(3), 0.0003, 4.0)
    assert "force" not in learned_z_modes(aligned, fn, vn)


def test_reference_frame_does_not_depend_on_the_objects_orientation() -> None:
    """Two frames: the motion repeats in "a" before the middle and in "b" after. Rotating the
    frames' axes (the objects' orientation) must not move the switch."""
    rng = np.random.default_rng(4)
    n_demos, n = 8, 500
    t = np.arange(n) / RATE
    motion = np.stack([0.1 * np.sin(t), 0.05 * np.cos(2 * t), 0.02 * t], axis=1)
    half = n // 2

    def build(rotations: list[Rotation]) -> np.ndarray:
        out = np.zeros((n_demos, n, 2, len(VARIABLES)))
        for d in range(n_demos):
            for r, rotation in enumerate(rotations):
                scatter = np.zeros((n, 3))
                wrong = slice(half, n) if r == 0 else slice(0, half)
                scatter[wrong] = rng.normal(0.0, 0.05, 3)  # placement difference
                p = rotation.apply(motion + scatter + rng.normal(0.0, 1e-3, (n, 3)))
                out[d, :, r, 1:4] = p
        return out

    settings = ControlSettings()
    indices = []
    for rotations in (
        [Rotation.identity(), Rotation.identity()],
        [Rotation.random(random_state=5), Rotation.random(random_state=6)],
    ):
        aligned = build(rotations)
        criterion = variance_criterion(aligned, settings.frames(settings.variance_window_s))
        result = segment(
            t,
            criterion.criterion,
            ("a", "b"),
            evidence_of(aligned, criterion, (0.01, 1e-4), settings),
            reference_window=settings.frames(1.0),
            mode_window=settings.frames(1.0),
            merge_tolerance_s=0.3,
            min_segment_s=1.0,
            extensions=(),
        )
        assert [s.reference for s in result.segments] == ["a", "b"]
        indices.append(result.boundaries[0])
    assert abs(indices[0] - t[half]) <= 0.1 and abs(indices[1] - t[half]) <= 0.1
