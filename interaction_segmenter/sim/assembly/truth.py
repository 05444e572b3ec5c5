"""Ground truth of a simulated assembly: the ideal poses, the tracker's samples of them,
and the labels (phases of hands, fingers and object pairs; constraints; assembly order) as
io/labels.py defines them."""

from __future__ import annotations

import numpy as np

from interaction_segmenter.common.types import (
    ConstraintEstimate,
    PairPhases,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.sim.assembly.style import POSE_TOPIC, SimulatedAssembly
from interaction_segmenter.sim.assembly.world import AssemblyWorld
from interaction_segmenter.sim.motion import (
    FloatArray,
    intervals_from_mask,
    invert_pose,
    matrices_to_arrays,
)
from interaction_segmenter.sim.tracker import common_tracker_offset, track_body


def simulated_assembly(sim: AssemblyWorld, seed: int) -> SimulatedAssembly:
    """What the simulation `sim` (run) produced: scene, ideal poses, the tracker's samples,
    the ground-truth labels."""
    n_frames = sim.frame
    times = np.arange(n_frames, dtype=np.float64) * sim.dt
    finger_names = [f.name for hand in sim.hands.values() for f in hand.fingers]
    hands = {hand.name: tuple(f.name for f in hand.fingers) for hand in sim.hands.values()}
    scene = Scene(
        rate_hz=sim.style.rate_hz,
        pose_topic=POSE_TOPIC,
        hands=hands,
        objects=tuple(sim.parts),
    )
    poses = np.concatenate(
        [np.stack(sim.finger_record, axis=1), np.stack(sim.part_record, axis=1)], axis=0
    )
    positions, quaternions = matrices_to_arrays(poses)
    bodies = (*finger_names, *sim.parts)
    truth = PoseTracks(
        bodies=bodies,
        times=times,
        positions=positions,
        quaternions=quaternions,
        valid=np.ones((len(bodies), n_frames), dtype=bool),
    )
    common = common_tracker_offset(sim.rng, times, sim.style.rate_hz, sim.style.tracker)
    samples = {
        body: track_body(
            sim.rng,
            times,
            positions[index],
            quaternions[index],
            sim.style.rate_hz,
            sim.style.tracker,
            common,
        )
        for index, body in enumerate(bodies)
    }
    labels = _labels(sim, scene, times)
    return SimulatedAssembly(seed, sim.style, scene, truth, samples, labels, sim.actions)


def _labels(sim: AssemblyWorld, scene: Scene, times: FloatArray) -> Results:
    n_frames = len(times)
    contact: dict[tuple[str, str], np.ndarray] = {}
    for episode in sim.episodes:
        last = episode.last_frame if episode.last_frame >= 0 else n_frames - 1
        for part in episode.parts:
            mask = contact.setdefault((episode.finger, part), np.zeros(n_frames, dtype=bool))
            mask[episode.first_frame : last + 1] = True
    phases: list[PairPhases] = []
    for hand, fingers in scene.hands.items():
        for part in sim.parts:
            masks = [contact.get((f, part), np.zeros(n_frames, dtype=bool)) for f in fingers]
            vote = np.sum(masks, axis=0) >= 2
            if vote.any():
                phases.append(PairPhases(hand, part, intervals_from_mask(times, vote)))
    for (finger, part), mask in sorted(contact.items()):
        phases.append(PairPhases(finger, part, intervals_from_mask(times, mask)))

    # Assembly order: first attachment time; at a tie the part attached to comes first.
    order: list[str] = []
    for _, parent, child, before, moved in sim.attachments:
        for part in (parent, *before, child, *moved):
            if part not in order:
                order.append(part)
    rank = {part: index for index, part in enumerate(order)}
    since: dict[tuple[str, str], int] = {}
    for frame, _, _, before, moved in sim.attachments:
        for first in before:
            for second in moved:
                a, b = sorted((first, second), key=rank.__getitem__)
                since.setdefault((a, b), frame)
    constraints: list[ConstraintEstimate] = []
    for (a, b), frame in sorted(since.items(), key=lambda item: (item[1], item[0])):
        phases.append(PairPhases(a, b, [(float(times[frame]), float(times[-1]))]))
        group = sim.group_of[a]
        relative = invert_pose(group.members[a]) @ group.members[b]
        _, quaternion = matrices_to_arrays(relative[None])
        constraints.append(
            ConstraintEstimate(
                parent=a,
                child=b,
                translation=relative[:3, 3].copy(),
                rotation=quaternion[0],
                sample_count=n_frames - frame,
                time_established=float(times[frame]),
            )
        )
    return Results(phases=phases, constraints=constraints, assembly_order=order)
