"""Synthetic benchmark recordings: many bodies, realistic tracker timing, some interactions.

Not ground truth for accuracy (the simulator is); only load with a plausible shape: bodies
sampled asynchronously around the nominal rate with jitter and rare dropouts, hands that
pick objects up and carry them for a while, objects otherwise at rest.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from interaction_segmenter.common.types import BodySamples, Scene
from interaction_segmenter.io.bag_writer import write_bag
from interaction_segmenter.io.scene import save_scene


def benchmark_scene(n_bodies: int, rate_hz: float = 120.0) -> Scene:
    """Two hands of three fingers and n_bodies - 6 objects."""
    hands = {
        "right_hand": ("right_thumb", "right_index", "right_middle"),
        "left_hand": ("left_thumb", "left_index", "left_middle"),
    }
    objects = tuple(f"part_{i:02d}" for i in range(n_bodies - 6))
    return Scene(rate_hz=rate_hz, pose_topic="/mocap/{body}/pose", hands=hands, objects=objects)


def benchmark_samples(scene: Scene, duration_s: float, seed: int = 0) -> dict[str, BodySamples]:
    rng = np.random.default_rng(seed)
    rate = scene.rate_hz
    frames = int(duration_s * rate)
    t = 1_700_000_000.0 + np.arange(frames) / rate
    n_objects = len(scene.objects)
    rest = rng.uniform(-0.5, 0.5, (n_objects, 3)) * [1, 1, 0]
    object_pos = np.repeat(rest[:, None, :], frames, axis=1)
    object_rot = np.repeat(
        Rotation.random(n_objects, random_state=seed).as_quat()[:, None], frames, 1
    )
    samples: dict[str, BodySamples] = {}
    for h, (_hand, fingers) in enumerate(scene.hands.items()):
        # The hand wanders; every ~8 s it carries a random object for 2-4 s.
        phase = rng.uniform(0, 2 * np.pi, 3)
        hand = 0.4 * np.stack([np.sin(0.3 * (t - t[0]) + phase[i]) for i in range(3)], axis=1)
        hand[:, 2] = 0.15 + 0.1 * np.abs(hand[:, 2])
        start = int(rng.uniform(1, 4) * rate)
        while start < frames - 4 * rate:
            length = int(rng.uniform(2, 4) * rate)
            obj = int(rng.integers(n_objects))
            offset = object_pos[obj, start] - hand[start]
            span = slice(start, start + length)
            object_pos[obj, span] = hand[span] + offset
            object_pos[obj, start + length :] = object_pos[obj, start + length - 1]
            start += length + int(rng.uniform(4, 8) * rate)
        for i, finger in enumerate(fingers):
            offset = np.array([0.0, 0.015 * (i - 1), 0.03]) * (1 if h == 0 else -1)
            samples[finger] = _tracked(t, hand + offset, np.tile([0, 0, 0, 1.0], (frames, 1)), rng)
    for index, name in enumerate(scene.objects):
        samples[name] = _tracked(t, object_pos[index], object_rot[index], rng)
    return samples


def _tracked(t: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, rng) -> BodySamples:
    """Tracker output: stamp jitter, 1 % dropped samples, 0.3 mm noise, random quaternion sign."""
    keep = rng.random(len(t)) > 0.01
    stamps = t + rng.uniform(0, 2e-4, len(t))
    noisy = positions + rng.normal(0, 3e-4, positions.shape)
    signs = np.where(rng.random(len(t)) < 0.5, -1.0, 1.0)[:, None]
    return BodySamples(stamps[keep], noisy[keep], (quaternions * signs)[keep])


def write_benchmark_bag(
    folder: Path, n_bodies: int, duration_s: float, rate_hz: float = 120.0
) -> tuple[Path, Path]:
    """(bag, scene file) of a synthetic recording, written into `folder`."""
    scene = benchmark_scene(n_bodies, rate_hz)
    folder.mkdir(parents=True, exist_ok=True)
    scene_file = folder / "scene.yaml"
    save_scene(scene, scene_file)
    bag = write_bag(folder / "bag", scene, benchmark_samples(scene, duration_s), compress=False)
    return bag, scene_file
