"""Plain data shared by every layer: scenes, pose tracks, phases, constraints.

Conventions (the design's contracts):
* times are seconds on the bag / header clock (float64);
* positions are metres; quaternions are (x, y, z, w), unit norm;
* a missing sample (occlusion) is `valid[b, t] == False`; the position / quaternion
  stored there is unspecified (readers put zeros) and must not be used.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

# The per-body pose message types a scene may name (`pose_type`), by their ROS type name.
# Pose (no header) is stamped at arrival: the bag's receive time, the node's clock live.
POSE_TYPES = {
    "PoseStamped": "geometry_msgs/msg/PoseStamped",
    "TransformStamped": "geometry_msgs/msg/TransformStamped",
    "Pose": "geometry_msgs/msg/Pose",
}


@dataclass(frozen=True)
class Scene:
    """Which bodies exist and what they are (the scene YAML file)."""

    rate_hz: float
    pose_topic: str  # pattern with "{body}", e.g. "/mocap/{body}/pose"
    hands: dict[str, tuple[str, ...]]  # hand name -> its finger bodies
    objects: tuple[str, ...]
    # Optional streams of the kinesthetic and glove families (None: not in this scene).
    wrench_topic: str | None = None
    tactile_topic: str | None = None
    joint_state_topic: str | None = None
    tf_topic: str | None = None  # "/tf": poses come as tf2_msgs/TFMessage instead
    # Per-body pose topics overriding pose_topic (e.g. the robot driver's /ee/pose beside mocap).
    body_topics: dict[str, str] = field(default_factory=dict)
    glove_body: str | None = None  # the tracked body that wears the data glove
    end_effector: str | None = None  # the robot's end-effector body (kinesthetic demos)
    # Message type of the per-body pose topics (`pose_topic`, `body_topics`): see POSE_TYPES.
    pose_type: str = "PoseStamped"
    # Bodies tracked as single markers (scene ``markers: {name: point}``): position only; the
    # features that need their orientation carry no evidence (`phases.layout`).
    point_bodies: tuple[str, ...] = ()

    @property
    def fingers(self) -> tuple[str, ...]:
        return tuple(f for fingers in self.hands.values() for f in fingers)

    @property
    def bodies(self) -> tuple[str, ...]:
        """The bodies that form interaction pairs: fingers first (hand by hand), then objects."""
        return (*self.fingers, *self.objects)

    @property
    def tracked_bodies(self) -> tuple[str, ...]:
        """Every body whose pose is read: `bodies`, then the glove body and the end effector
        when they are not among them."""
        extra = [b for b in (self.glove_body, self.end_effector) if b and b not in self.bodies]
        return (*self.bodies, *dict.fromkeys(extra))

    def topic_of(self, body: str) -> str:
        """The pose topic of `body`: its `body_topics` entry, else the `pose_topic` pattern."""
        override = self.body_topics.get(body)
        return override if override is not None else self.pose_topic.format(body=body)

    @property
    def pose_msgtype(self) -> str:
        """The ROS type of the per-body pose topics, e.g. ``geometry_msgs/msg/PoseStamped``."""
        return POSE_TYPES[self.pose_type]

    def hand_of(self, finger: str) -> str:
        for hand, fingers in self.hands.items():
            if finger in fingers:
                return hand
        raise KeyError(f"{finger!r} is not a finger of any hand in the scene")


@dataclass
class BodySamples:
    """Raw pose samples of one body as the tracker delivered them, before the frame clock.

    Stamps are irregular and may have gaps; quaternions may come with either sign.
    """

    stamps: FloatArray  # (N,) seconds, increasing
    positions: FloatArray  # (N, 3)
    quaternions: FloatArray  # (N, 4) x, y, z, w


@dataclass
class StreamSamples:
    """A vector stream as delivered (wrench, tactile channels, glove joint angles)."""

    stamps: FloatArray  # (N,) seconds, increasing
    values: FloatArray  # (N, D)
    names: tuple[str, ...] = ()  # D channel names when the message carries them


@dataclass
class Recording:
    """Everything read from one bag for one scene, before the frame clock."""

    scene: Scene
    bodies: dict[str, BodySamples]  # every scene body; a body never seen has N = 0
    streams: dict[str, StreamSamples] = field(default_factory=dict)  # topic -> samples


@dataclass
class PoseTracks:
    """Poses of every body on a common frame clock, with a missing-sample mask."""

    bodies: tuple[str, ...]
    times: FloatArray  # (T,)
    positions: FloatArray  # (B, T, 3)
    quaternions: FloatArray  # (B, T, 4) x, y, z, w
    valid: BoolArray  # (B, T)

    def __post_init__(self) -> None:
        n_bodies, n_frames = len(self.bodies), len(self.times)
        if self.positions.shape != (n_bodies, n_frames, 3):
            raise ValueError(f"positions shape {self.positions.shape} != {(n_bodies, n_frames, 3)}")
        if self.quaternions.shape != (n_bodies, n_frames, 4):
            raise ValueError(
                f"quaternions shape {self.quaternions.shape} != {(n_bodies, n_frames, 4)}"
            )
        if self.valid.shape != (n_bodies, n_frames):
            raise ValueError(f"valid shape {self.valid.shape} != {(n_bodies, n_frames)}")

    def index(self, body: str) -> int:
        return self.bodies.index(body)

    @property
    def n_frames(self) -> int:
        return len(self.times)


def pair_name(a: str, b: str) -> str:
    """How every table, plot and message of this project writes a pair: ``a – b``."""
    return f"{a} – {b}"


@dataclass
class PairPhases:
    """Interaction phases of one pair: `a` a hand, finger or object; `b` an object."""

    a: str
    b: str
    intervals: list[tuple[float, float]] = field(default_factory=list)  # [t0, t1] seconds


@dataclass
class ConstraintEstimate:
    """Average pose of `child` in `parent`'s frame over their interaction phase(s)."""

    parent: str
    child: str
    translation: FloatArray  # (3,) metres, child origin in the parent frame
    rotation: FloatArray  # (4,) x, y, z, w
    translation_spread: float = 0.0  # RMS deviation, metres
    rotation_spread: float = 0.0  # RMS angle, radians
    sample_count: int = 0
    time_established: float = 0.0  # seconds


@dataclass
class Results:
    """What the analysis of one demonstration found (also the label-file format)."""

    phases: list[PairPhases] = field(default_factory=list)
    constraints: list[ConstraintEstimate] = field(default_factory=list)
    assembly_order: list[str] = field(default_factory=list)
    # What produced the file and how to read it (results files; labels need none): schema
    # version, t0 (the time origin tables and plots use), units, sources. See io.labels.
    metadata: dict[str, Any] = field(default_factory=dict)
