"""What a motion-capture tracker delivers for one body, given its ideal trajectory.

Real trackers (OptiTrack / Vicon through vrpn, ...) deliver each body asynchronously:
the effective per-body rate is below the nominal rate, stamps jitter, single samples and
short bursts go missing (gaps of a few to tens of ms), markers get occluded for 0.1-2 s,
the noise is coloured by the tracker's own filters, and quaternions come with either sign.
Magnetic trackers add slow drift (field distortion: mostly common to nearby bodies, see
`common_offset` of `track_body`) and, after a re-initialisation, a jump of every body at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from interaction_segmenter.common.stamps import split_nanoseconds, stamp_seconds
from interaction_segmenter.common.types import BodySamples
from interaction_segmenter.sim.motion import FloatArray, smooth_noise


@dataclass(frozen=True)
class TrackerStyle:
    """Imperfections of the tracker (all per body, drawn independently per body)."""

    rate_fraction: tuple[float, float] = (0.88, 0.98)  # effective rate / nominal rate
    stamp_jitter_s: float = 0.0006  # std of the sample interval jitter
    drop_probability: float = 0.04  # a sample (or a short burst) goes missing
    burst_max_samples: int = 4  # a dropped burst has 1..burst_max_samples samples
    occlusions_per_minute: float = 1.5  # occlusion dropouts of occlusion_s seconds
    occlusion_s: tuple[float, float] = (0.1, 2.0)
    position_noise_m: float = 0.0004  # smooth (filtered) noise std
    position_white_noise_m: float = 0.0001
    rotation_noise_rad: float = 0.003
    noise_cutoff_hz: float = 6.0
    sign_flips_per_minute: float = 6.0  # persistent quaternion sign changes
    single_flip_probability: float = 0.01  # isolated flipped samples
    drift_m: float = 0.0  # slow drift of each body on its own (std), below drift_cutoff_hz
    drift_cutoff_hz: float = 0.05
    # Drift shared by all bodies (std) and re-initialisation jumps of every body at once;
    # applied by the caller through `track_body(common_offset=...)`.
    common_drift_m: float = 0.0
    reinit_jumps: int = 0
    reinit_jump_m: tuple[float, float] = (0.005, 0.02)


def _tracked_stamps(
    rng: np.random.Generator, start: float, end: float, nominal_rate_hz: float, style: TrackerStyle
) -> FloatArray:
    rate = nominal_rate_hz * rng.uniform(*style.rate_fraction)
    n_max = int((end - start) * rate) + 2
    intervals = 1.0 / rate + rng.normal(0.0, style.stamp_jitter_s, n_max)
    intervals = np.maximum(intervals, 0.3 / rate)
    stamps = start + rng.uniform(0.0, 1.0 / rate) + np.concatenate([[0.0], np.cumsum(intervals)])
    stamps = stamps[stamps <= end]
    keep = np.ones(len(stamps), dtype=bool)
    # Dropped samples and short bursts.
    for first in np.flatnonzero(rng.random(len(stamps)) < style.drop_probability):
        keep[first : first + rng.integers(1, style.burst_max_samples + 1)] = False
    # Occlusions: a Poisson number of dropouts of 0.1-2 s.
    n_occlusions = rng.poisson(style.occlusions_per_minute * (end - start) / 60.0)
    for _ in range(n_occlusions):
        begin = rng.uniform(start, end)
        keep &= ~((stamps >= begin) & (stamps < begin + rng.uniform(*style.occlusion_s)))
    return quantized_stamps(stamps[keep])


def quantized_stamps(seconds: FloatArray) -> FloatArray:
    """Stamps on whole microseconds, converted the way every reader converts a header stamp
    (`stamp_seconds(sec, nanosec)`), so they survive a bag round trip bit for bit."""
    nanoseconds = np.round(np.asarray(seconds) * 1e6).astype(np.int64) * 1000
    return stamp_seconds(*split_nanoseconds(nanoseconds))


def track_body(
    rng: np.random.Generator,
    times: FloatArray,
    positions: FloatArray,
    quaternions: FloatArray,
    nominal_rate_hz: float,
    style: TrackerStyle,
    common_offset: FloatArray | None = None,
) -> BodySamples:
    """Sample an ideal trajectory (times (T,), positions (T, 3), quaternions (T, 4)) as the
    tracker would, with the imperfections of `style`; `common_offset` (T, 3) is a position
    error shared by every body (drift, re-initialisation jumps: `common_tracker_offset`)."""
    stamps = _tracked_stamps(rng, float(times[0]), float(times[-1]), nominal_rate_hz, style)
    n = len(stamps)
    sampled_positions = np.stack([np.interp(stamps, times, positions[:, d]) for d in range(3)], 1)
    sampled_rotations = Slerp(times, Rotation.from_quat(quaternions))(stamps)
    if n > 1:
        rate = nominal_rate_hz
        sampled_positions += smooth_noise(
            rng, n, 3, rate, style.noise_cutoff_hz, style.position_noise_m
        )
        sampled_positions += rng.normal(0.0, style.position_white_noise_m, (n, 3))
        if style.drift_m > 0.0:
            sampled_positions += smooth_noise(rng, n, 3, rate, style.drift_cutoff_hz, style.drift_m)
        if common_offset is not None:
            sampled_positions += np.stack(
                [np.interp(stamps, times, common_offset[:, d]) for d in range(3)], 1
            )
        rotation_noise = smooth_noise(
            rng, n, 3, rate, style.noise_cutoff_hz, style.rotation_noise_rad
        )
        sampled_rotations = Rotation.from_rotvec(rotation_noise) * sampled_rotations
    sampled_quaternions = np.asarray(sampled_rotations.as_quat(), dtype=np.float64).reshape(n, 4)
    # Make the sign continuous first, then flip persistent segments and isolated samples.
    if n > 1:
        dots = np.sum(sampled_quaternions[1:] * sampled_quaternions[:-1], axis=1)
        sampled_quaternions[1:][np.cumsum(dots < 0.0) % 2 == 1] *= -1.0
        sign = np.ones(n)
        n_flips = rng.poisson(style.sign_flips_per_minute * (stamps[-1] - stamps[0]) / 60.0)
        for index in rng.integers(0, n, n_flips):
            sign[index:] *= -1.0
        sign[rng.random(n) < style.single_flip_probability] *= -1.0
        sampled_quaternions *= sign[:, None]
    return BodySamples(
        stamps=stamps,
        positions=np.asarray(sampled_positions, dtype=np.float64).reshape(n, 3),
        quaternions=sampled_quaternions,
    )


def common_tracker_offset(
    rng: np.random.Generator, times: FloatArray, rate_hz: float, style: TrackerStyle
) -> FloatArray | None:
    """The position error (T, 3) shared by all bodies: slow common drift plus
    `reinit_jumps` steps (a re-initialised tracker: every body jumps by the same vector at
    the same instant, so relative poses are unchanged). None when the style has neither."""
    if style.common_drift_m <= 0.0 and style.reinit_jumps <= 0:
        return None
    offset = slow_noise(rng, times, style.drift_cutoff_hz, style.common_drift_m)
    for _ in range(style.reinit_jumps):
        when = rng.uniform(times[0] + 0.2 * (times[-1] - times[0]), times[-1])
        direction = rng.normal(0.0, 1.0, 3)
        direction /= np.linalg.norm(direction)
        offset[times >= when] += direction * rng.uniform(*style.reinit_jump_m)
    return offset


def slow_noise(
    rng: np.random.Generator, times: FloatArray, cutoff_hz: float, std: float
) -> FloatArray:
    """Smooth noise (T, 3) below `cutoff_hz` at arbitrary `times`: drawn on a coarse clock of
    8 x cutoff (where the filter's start-up transient fits in its padding; at the frame rate
    a 0.05 Hz filter would ring for tens of seconds) and interpolated."""
    if len(times) == 0 or std == 0.0:
        return np.zeros((len(times), 3))
    coarse_rate = 8.0 * cutoff_hz
    n_coarse = int((times[-1] - times[0]) * coarse_rate) + 2
    coarse = smooth_noise(rng, n_coarse, 3, coarse_rate, cutoff_hz, std)
    coarse_times = times[0] + np.arange(n_coarse) / coarse_rate
    return np.stack([np.interp(times, coarse_times, coarse[:, d]) for d in range(3)], 1)
