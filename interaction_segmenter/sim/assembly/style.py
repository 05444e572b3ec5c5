"""The assembly simulation's parts, style presets and what a simulation returns."""

from __future__ import annotations

from dataclasses import dataclass, field

from interaction_segmenter.common.types import (
    BodySamples,
    PoseTracks,
    Results,
    Scene,
)
from interaction_segmenter.sim.tracker import TrackerStyle

# Part name -> box size (length along x, width along y (the grasp axis), height along z), m.
PART_SIZES: dict[str, tuple[float, float, float]] = {
    "base_plate": (0.24, 0.07, 0.02),
    "long_side_1": (0.20, 0.05, 0.012),
    "short_side_1": (0.12, 0.05, 0.012),
    "handle": (0.10, 0.025, 0.025),
    "bracket": (0.08, 0.035, 0.02),
    "long_side_2": (0.20, 0.05, 0.012),
    "cap": (0.07, 0.05, 0.015),
}
BASE_PART = "base_plate"
SLOTS_ON_BASE = (-0.095, -0.048, 0.0, 0.048, 0.095)
POSE_TOPIC = "/mocap/{body}/pose"


@dataclass(frozen=True)
class AssemblyStyle:
    """How the demonstrator behaves. Ranges are (low, high), drawn uniformly per use."""

    rate_hz: float = 120.0
    n_parts: tuple[int, int] = (3, 5)  # inclusive range, 3..6
    reach_speed_m_s: float = 0.40
    transport_speed_m_s: float = 0.30
    duration_jitter: float = 0.15  # relative spread of every movement duration
    lift_height_m: tuple[float, float] = (0.06, 0.12)
    finger_close_s: tuple[float, float] = (0.15, 0.30)
    finger_stagger_s: tuple[float, float] = (0.0, 0.07)
    settle_s: tuple[float, float] = (0.08, 0.25)  # fingers closed -> part starts moving
    hold_before_release_s: tuple[float, float] = (0.15, 0.40)
    descend_s: tuple[float, float] = (0.40, 0.65)
    idle_gap_s: tuple[float, float] = (0.4, 1.8)
    long_idle_probability: float = 0.25
    long_idle_s: tuple[float, float] = (2.5, 5.0)
    grasp_offset_m: float = 0.02  # along the part's long axis, uniform in +-offset
    hand_drift_m: float = 0.003  # slow drift of a hand (std)
    hand_drift_rad: float = 0.02
    hand_tremor_m: float = 0.0003
    finger_free_motion_m: float = 0.002  # fingers relative to a free hand (std)
    finger_jitter_m: float = 0.0003  # finger against the held part (std)
    finger_jitter_rad: float = 0.004
    slip_max_m: float = 0.0012  # total slip of a finger over one grasp
    slip_rate_m_s: float = 0.0008
    touches: tuple[int, int] = (1, 2)  # brief displacement touches per demonstration
    # Planned hand-phase length of a touch; the real one is up to 0.08 s shorter or 0.06 s
    # longer (finger stagger), so keep it within (1.08, 1.94) for touches of 1-2 s.
    touch_s: tuple[float, float] = (1.1, 1.9)
    touch_distance_m: tuple[float, float] = (0.03, 0.07)
    sub_assembly_probability: float = 0.8  # with 4+ parts
    handover_probability: float = 0.8
    # At the end the finished assembly is lifted, turned to look at it and put back: every
    # attached pair then moves together at least once (else a pair attached to a base that
    # never moves again shows no joint motion at all).
    inspection_probability: float = 1.0
    inspection_lift_m: tuple[float, float] = (0.10, 0.16)
    inspection_hold_s: tuple[float, float] = (0.6, 1.4)
    third_hand: bool = False  # a helper across the table takes the hand-over (cooperative)
    # After a release the hand may stay next to (or on) the part, still, for a while, and
    # may then grasp the same part again and slide it (a re-grasp after a pause).
    rest_after_release_probability: float = 0.0
    rest_after_release_s: tuple[float, float] = (3.0, 30.0)
    rest_offset_m: tuple[float, float] = (0.01, 0.05)  # how far the hand stays from the part
    regrasp_probability: float = 0.0  # after such a rest
    max_duration_s: float = 400.0
    tracker: TrackerStyle = field(default_factory=TrackerStyle)


STYLES: dict[str, AssemblyStyle] = {
    "default": AssemblyStyle(),
    # A quick, steady demonstrator on a clean tracker.
    "brisk": AssemblyStyle(
        reach_speed_m_s=0.55,
        transport_speed_m_s=0.42,
        lift_height_m=(0.05, 0.09),
        settle_s=(0.05, 0.15),
        hold_before_release_s=(0.1, 0.25),
        idle_gap_s=(0.3, 1.2),
        long_idle_probability=0.15,
        grasp_offset_m=0.01,
        hand_drift_m=0.002,
        finger_jitter_m=0.0002,
        touch_s=(1.1, 1.5),
        tracker=TrackerStyle(
            drop_probability=0.02, occlusions_per_minute=1.0, position_noise_m=0.0003
        ),
    ),
    # A slow, hesitant demonstrator on a noisier tracker with more occlusions.
    "hesitant": AssemblyStyle(
        reach_speed_m_s=0.28,
        transport_speed_m_s=0.22,
        duration_jitter=0.25,
        lift_height_m=(0.08, 0.15),
        settle_s=(0.15, 0.35),
        hold_before_release_s=(0.25, 0.6),
        idle_gap_s=(0.8, 2.5),
        long_idle_probability=0.35,
        grasp_offset_m=0.03,
        hand_drift_m=0.004,
        hand_tremor_m=0.0005,
        finger_jitter_m=0.0004,
        touch_s=(1.4, 1.92),
        tracker=TrackerStyle(
            rate_fraction=(0.8, 0.95),
            drop_probability=0.07,
            occlusions_per_minute=3.0,
            position_noise_m=0.0006,
            rotation_noise_rad=0.004,
        ),
    ),
    # A real tracker's and a real demonstrator's habits (issue 11): a magnetic tracker (bodies
    # at ~75 % of the nominal clock with irregular gaps, strongly low-passed noise, slow drift,
    # one re-initialisation jump), a partner's hand taking the hand-over, hands resting still
    # next to parts after releasing them (seconds to tens of seconds), re-grasps of the same
    # part after such a pause, parts slid further along the table.
    "realistic": AssemblyStyle(
        reach_speed_m_s=0.35,
        transport_speed_m_s=0.26,
        duration_jitter=0.2,
        idle_gap_s=(0.6, 2.0),
        touches=(1, 2),
        touch_distance_m=(0.04, 0.12),
        third_hand=True,
        rest_after_release_probability=0.5,
        regrasp_probability=0.4,
        max_duration_s=700.0,
        tracker=TrackerStyle(
            rate_fraction=(0.88, 0.94),
            stamp_jitter_s=0.0015,
            drop_probability=0.04,
            burst_max_samples=6,
            occlusions_per_minute=1.5,
            position_noise_m=0.0005,
            rotation_noise_rad=0.004,
            noise_cutoff_hz=2.5,
            drift_m=0.0005,
            common_drift_m=0.003,
            reinit_jumps=1,
        ),
    ),
}


@dataclass(frozen=True)
class SimulatedAction:
    """One task a hand performed, for plots and sanity checks."""

    hand: str
    kind: str  # relocate | attach | push | give | take | inspect | rest (still, after
    # a release) | regrasp (of the part rested beside)
    part: str
    start: float
    end: float


@dataclass
class SimulatedAssembly:
    """An assembly demonstration with its ground truth."""

    seed: int
    style: AssemblyStyle
    scene: Scene
    truth: PoseTracks  # ideal poses of every scene body at the nominal rate
    samples: dict[str, BodySamples]  # what the tracker delivered, per body
    labels: Results  # hand, finger and object-pair phases, constraints, assembly order
    actions: list[SimulatedAction]

    @property
    def duration(self) -> float:
        return float(self.truth.times[-1] - self.truth.times[0])
