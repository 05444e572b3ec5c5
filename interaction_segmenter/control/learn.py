"""The batch method: demonstrations in, a controller (segments, stiffness, force models) out.

resample every demonstration onto one clock -> alignment features -> medoid reference ->
banded DTW of every demonstration onto it -> parameters per reference frame, warped onto the
reference clock -> variance criterion -> reference frame / variable of interest per time,
segmentation points, segments -> stiffness profile and per segment -> force models (GMM/GMR) ->
segment times mapped back onto every demonstration's own clock through its warping path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from interaction_segmenter.control.criterion import (
    Criterion,
    combine,
    known_variances,
    variance_criterion,
)
from interaction_segmenter.control.demo import DemoFrames, DemoInput, DemoInputError, resample_demo
from interaction_segmenter.control.dtw import (
    band_frames,
    dtw_path,
    medoid,
    reference_to_demo_time,
    warp_onto_reference,
)
from interaction_segmenter.control.force_model import ForceModel, fit_force_models
from interaction_segmenter.control.parameters import (
    TOOL,
    WORLD,
    frame_parameters,
    nominal_orientations,
)
from interaction_segmenter.control.repetition import Unit, cut, units_of
from interaction_segmenter.control.segmentation import Evidence, Segment, Segmentation, segment
from interaction_segmenter.control.settings import ControlSettings
from interaction_segmenter.control.stiffness import segment_stiffness, stiffness_profile

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass
class AlignmentFeatures:
    """How a demonstration becomes the DTW feature rows (stored for the online tracker)."""

    objects: tuple[str, ...]  # distances to these; world position when empty
    mean: FloatArray
    scale: FloatArray

    def raw(
        self,
        ee_positions: FloatArray,
        ee_velocity: FloatArray,
        force: FloatArray,
        objects: dict[str, tuple[FloatArray, FloatArray]],
    ) -> FloatArray:
        return raw_features(ee_positions, ee_velocity, force, objects, self.objects)

    def normalise(self, raw: FloatArray) -> FloatArray:
        return np.asarray((raw - self.mean) / self.scale)

    def __call__(self, frames: DemoFrames) -> FloatArray:
        velocity = frame_velocity(frames)
        return self.normalise(self.raw(frames.ee_positions, velocity, frames.force, frames.objects))


def frame_velocity(frames: DemoFrames) -> FloatArray:
    if frames.n_frames < 2:
        return np.zeros_like(frames.ee_positions)
    rate = 1.0 / (frames.times[1] - frames.times[0])
    return np.asarray(np.gradient(frames.ee_positions, axis=0) * rate)


def raw_features(
    ee_positions: FloatArray,
    ee_velocity: FloatArray,
    force: FloatArray,
    objects: dict[str, tuple[FloatArray, FloatArray]],
    names: tuple[str, ...],
) -> FloatArray:
    """Columns: force magnitude, the distance to every object (placement-invariant) or the world
    position of the end effector when there are no objects, and the end-effector speed: the
    strokes of a contact phase differ little in distance but a lot in speed. Speed, not
    velocity: the direction of a motion depends on where the objects were placed."""
    columns = [np.linalg.norm(force, axis=-1)]
    if names:
        for name in names:
            columns.append(np.linalg.norm(ee_positions - objects[name][0], axis=-1))
    else:
        columns.extend(np.moveaxis(ee_positions, -1, 0))
    columns.append(np.linalg.norm(ee_velocity, axis=-1))
    return np.stack(columns, axis=-1)


def rest_noise(frames: Sequence[DemoFrames], rest_s: float) -> tuple[float, float]:
    """The noise floor, from the data: the variance of one force component and of one velocity
    component over the first `rest_s` of every demonstration (a demonstration starts at rest,
    the same stretch the wrench bias is taken from), averaged. At least 2 frames are used."""
    force, velocity = [], []
    for f in frames:
        n = max(2, round(float(rest_s / (f.times[1] - f.times[0]))) + 1) if f.n_frames > 1 else 1
        velocity.append(frame_velocity(f)[:n].var(axis=0).mean())
        if f.force_known is None or f.force_known[:n].all():  # interpolation is no noise
            force.append(f.force[:n].var(axis=0).mean())
    return float(np.mean(force)) if force else 0.0, float(np.mean(velocity))


def evidence_of(
    aligned: FloatArray, criterion: Criterion, noise: tuple[float, float], settings: ControlSettings
) -> Evidence:
    """What the segmentation decides from, besides C: means and trial variances of force and
    velocity in every frame, the raw variances, the noise floor (force, velocity) and the
    options."""
    force, velocity = aligned[..., 4:7], aligned[..., 13:16]
    return Evidence(
        force.mean(axis=0),
        force.var(axis=0),
        velocity.mean(axis=0),
        velocity.var(axis=0),
        noise[0],
        noise[1],
        criterion.var_win,
        criterion.var_trial,
        (settings.contact_force_n, settings.contact_speed_mps) if settings.force_prior else None,
        per_episode=settings.mode_decision == "episode",
        frame_trace=settings.frame_choice == "trace",
    )


def without_stale(
    aligned: FloatArray,
    known: list[NDArray[np.bool_]],
    paths: list[IntArray],
    criterion: Criterion,
    evidence: Evidence,
    settings: ControlSettings,
) -> tuple[Criterion, Evidence]:
    """The force and torque statistics over the demonstrations whose wrench is known at each
    frame of the reference clock (a frame is known where most frames matched to it are): a
    stale sensor stretch (interpolated across) neither repeats nor varies."""
    n_ref = aligned.shape[1]
    warped = np.stack(
        [
            warp_onto_reference(k.astype(np.float64)[:, None], p, n_ref)[:, 0] > 0.5
            for k, p in zip(known, paths, strict=True)
        ]
    )
    var_trial, var_win = criterion.var_trial.copy(), criterion.var_win.copy()
    window = settings.frames(settings.variance_window_s)
    means = {}
    for columns in (slice(4, 7), slice(10, 13)):  # F, T
        mean, trial, win = known_variances(aligned[..., columns], warped, window)
        var_trial[..., columns], var_win[..., columns] = trial, win
        means[columns.start] = (mean, trial)
    evidence.mean_force, evidence.var_force = means[4]
    evidence.var_win, evidence.var_trial = var_win, var_trial
    return combine(var_trial, var_win, settings.normalisation), evidence


@dataclass
class Learned:
    settings: ControlSettings
    references: tuple[str, ...]
    reference_demo: int
    demos: list[DemoFrames]  # the trials: the input demonstrations, or their repetitions
    features: AlignmentFeatures
    reference_features: FloatArray  # (T, F) normalised rows of the reference demonstration
    paths: list[IntArray]  # per demo (L, 2): reference index, demo index
    aligned: FloatArray  # (N, T, R, V)
    criterion: Criterion
    mean_force: FloatArray  # (T, R, 3) mean aligned force in every reference frame
    segmentation: Segmentation
    lam: FloatArray  # (T, 6)
    stiffness: FloatArray  # (T, 6)
    force_models: list[ForceModel]
    nominal: dict[str, FloatArray]
    sources: list[DemoFrames] | None = None  # the input demonstrations, resampled
    units: list[Unit] | None = None  # per trial (demonstration, first, end frame) if cut
    unit_contacts: list[tuple[int, int]] | None = None  # per trial: its contact (first, end)

    @property
    def times(self) -> FloatArray:
        return self.demos[self.reference_demo].times

    @property
    def reference_source(self) -> int:
        """The input demonstration the reference trial comes from."""
        return self.units[self.reference_demo][0] if self.units else self.reference_demo

    def trial_segments(self, trial: int) -> list[Segment]:
        mapped = map_segments(
            self.segmentation.segments, self.paths[trial], self.times, self.demos[trial].times
        )
        if self.unit_contacts is not None:
            first, end = self.unit_contacts[trial]
            times = self.demos[trial].times
            snap_force_edges(mapped, times[first], times[min(end, len(times) - 1)])
        return mapped

    def demo_segments(self, index: int) -> list[Segment]:
        """The segments with their times on input demonstration `index`'s own clock (its
        repetitions' segments joined: a segment that runs on across a cut is one)."""
        if not self.units:
            return self.trial_segments(index)
        joined: list[Segment] = []
        for trial, (d, _, _) in enumerate(self.units):
            if d != index:
                continue
            for s in self.trial_segments(trial):
                if joined and joined[-1].reference == s.reference and joined[-1].modes == s.modes:
                    joined[-1].t_end = s.t_end
                    continue
                if joined:
                    joined[-1].t_end = s.t_start  # the cut: one frame's gap closed
                joined.append(s)
        return joined


def snap_force_edges(segments: list[Segment], start: float, end: float) -> None:
    """A repetition's force segment from its own contact: the edges of the stretch of segments
    with a force axis moved onto the contact's [start, end) (found in this repetition's force by
    the same half-plateau rule), where that keeps every segment's order. A warping path maps the
    template's edges only as well as the two contacts' shapes match (a slower press in one
    repetition, a plateau that sags in another); the contact is measured directly."""
    forced = [i for i, s in enumerate(segments) if "force" in s.modes.values()]
    if not forced:
        return
    a, b = forced[0], forced[-1]
    if not segments[a].t_start < end or not start < segments[b].t_end:
        return  # the mapped force stretch does not overlap this contact
    low = segments[a - 1].t_start if a > 0 else -np.inf
    high = segments[b + 1].t_end if b + 1 < len(segments) else np.inf
    if a > 0 and low < start < segments[a].t_end:
        segments[a].t_start = segments[a - 1].t_end = start
    if b + 1 < len(segments) and segments[b].t_start < end < high:
        segments[b].t_end = segments[b + 1].t_start = end


def map_segments(
    segments: list[Segment], path: IntArray, reference_times: FloatArray, demo_times: FloatArray
) -> list[Segment]:
    edges = [segments[0].t_start] + [s.t_end for s in segments]
    mapped = reference_to_demo_time(np.asarray(edges), path, reference_times, demo_times)
    mapped[0], mapped[-1] = demo_times[0], demo_times[-1]
    return [
        Segment(float(mapped[i]), float(mapped[i + 1]), s.reference, dict(s.modes), s.stiffness)
        for i, s in enumerate(segments)
    ]


def learn(
    demos: Sequence[DemoInput],
    settings: ControlSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> Learned:
    settings = settings or ControlSettings()
    step = progress or (lambda _message: None)
    if len(demos) < 2:
        raise DemoInputError("learning a controller needs at least 2 demonstrations")
    frames = []
    for demo in demos:
        frames.append(
            resample_demo(
                demo, settings.rate_hz, settings.bias_window_s, settings.variance_window_s
            )
        )
        step(f"resampled {demo.name}")
    objects = tuple(sorted(frames[0].objects))
    for f in frames[1:]:
        if tuple(sorted(f.objects)) != objects:
            raise DemoInputError(
                f"{f.name}: objects {sorted(f.objects)} differ from {frames[0].name}'s "
                f"{list(objects)}"
            )
    if TOOL in objects:
        raise DemoInputError(f"an object may not be named {TOOL!r}: the tool frame's name")
    references = (WORLD, *objects, *((TOOL,) if settings.tool_frame else ()))
    noise = rest_noise(frames, settings.bias_window_s)  # on the whole demonstrations: at rest
    sources = frames
    units, unit_contacts = None, None
    if settings.repetitions == "auto":
        repetitive = units_of(frames, noise[0], settings.frames(settings.mode_window_s))
        if repetitive is not None:
            units, unit_contacts = repetitive
    if units is not None:
        frames = [cut(sources[d], a, b, k) for k, (d, a, b) in enumerate(units)]

    raw = [
        raw_features(f.ee_positions, frame_velocity(f), f.force, f.objects, objects) for f in frames
    ]
    known = [np.ones(f.n_frames, bool) if f.force_known is None else f.force_known for f in frames]
    pooled = np.concatenate([r[k] for r, k in zip(raw, known, strict=True)])
    scale = pooled.std(axis=0)
    features = AlignmentFeatures(objects, pooled.mean(axis=0), np.where(scale > 1e-9, scale, 1.0))
    rows = [features(f) for f in frames]
    for r, k in zip(rows, known, strict=True):
        r[~k, 0] = 0.0  # |F| unknown (stale): the pooled mean, neither contact nor rest
    reference, _ = medoid(rows, settings.dtw_band)
    step(f"reference demonstration: {frames[reference].name}")
    n_ref = frames[reference].n_frames
    paths = []
    for r in rows:
        _, path = dtw_path(rows[reference], r, band_frames(n_ref, settings.dtw_band))
        paths.append(path)
    step("aligned")

    nominal = nominal_orientations(frames, references)
    aligned = np.stack(
        [
            warp_onto_reference(frame_parameters(f, references, nominal), p, n_ref)
            for f, p in zip(frames, paths, strict=True)
        ]
    )
    window = settings.frames(settings.variance_window_s)
    criterion = variance_criterion(aligned, window, settings.normalisation)
    times = frames[reference].times
    evidence = evidence_of(aligned, criterion, noise, settings)
    if any(f.force_known is not None for f in frames):
        criterion, evidence = without_stale(aligned, known, paths, criterion, evidence, settings)
    mean_force = evidence.mean_force  # (T, R, 3) F in every frame
    evidence.tool = references.index(TOOL) if TOOL in references else None
    segmentation = segment(
        times,
        criterion.criterion,
        references,
        evidence,
        reference_window=settings.frames(settings.reference_window_s),
        mode_window=settings.frames(settings.mode_window_s),
        merge_tolerance_s=settings.merge_tolerance_s,
        min_segment_s=settings.min_segment_s,
        extensions=settings.extensions,
        open_ends=units is not None,
    )
    lam, stiffness = stiffness_profile(
        criterion.criterion, segmentation.reference_index, settings, segmentation.force_allowed
    )
    segment_stiffness(times, stiffness, segmentation.segments)
    step("segmented")
    force_models = fit_force_models(aligned, times, segmentation.segments, references, settings)
    step("force models")
    return Learned(
        settings=settings,
        references=references,
        reference_demo=reference,
        demos=frames,
        sources=sources,
        units=units,
        unit_contacts=unit_contacts if settings.contact_edges == "unit" else None,
        features=features,
        reference_features=rows[reference],
        paths=paths,
        aligned=aligned,
        criterion=criterion,
        mean_force=mean_force,
        segmentation=segmentation,
        lam=lam,
        stiffness=stiffness,
        force_models=force_models,
        nominal=nominal,
    )
