"""Settings of the variance-criterion method (one frozen dataclass, stored in controller.json).

Windows are in seconds on the aligned (reference demonstration's) clock; the defaults are the
values the accuracy tests were run with (docs/control.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

# torque: the rotational axes choose orientation vs torque; velocity: a third mode per axis
# (chosen per segment); tactile: the tactile sum may decide a pressing episode for force.
# (Distance, orientation, torque, velocity and the tactile sum are always computed, in the
# criterion arrays; these only decide what competes for an axis.)
EXTENSIONS = ("torque", "velocity", "tactile")


@dataclass(frozen=True)
class ControlSettings:
    rate_hz: float = 50.0  # the one clock every stream of a demo is resampled onto
    bias_window_s: float = 0.3  # wrench bias = median of the first stretch (sensor frame)
    dtw_band: float = 0.15  # Sakoe-Chiba band, fraction of the reference length
    variance_window_s: float = 0.6  # Var_win: sliding window over time
    normalisation: str = "separate"  # "separate" (min-max each variance) | "shared" (one scale)
    reference_window_s: float = 1.0  # w1: majority window of the reference frame
    mode_window_s: float = 1.0  # w2: majority window of the per-axis variable of interest
    merge_tolerance_s: float = 0.3  # segmentation points closer than this are merged
    min_segment_s: float = 1.0  # shorter segments are absorbed by their neighbours
    # force_prior: force is a candidate only above contact_force_n along the axis while the tool
    # moves slower than contact_speed_mps along it (a task prior, off: docs/control.md measures
    # it); without it, where the demonstrations consistently press along the axis.
    force_prior: bool = False
    # episode: force vs position once per pressing episode, on the variances scaled around it;
    # frames: per-frame argmax of C, window majority, then the episode's majority (the old way).
    mode_decision: str = "episode"
    # trace: the frame where the position's trial covariance trace is least (rotation-invariant);
    # axes: per-axis votes with the margin of C(P) (the old way).
    frame_choice: str = "trace"
    # auto: demonstrations with differing numbers of contacts (>= 2 each) are cut into one
    # contact each, and the repetitions are the trials (control/repetition.py); off: whole.
    repetitions: str = "auto"
    # tool_frame: the end effector's own frame is a frame for force where no reference frame has
    # a force that repeats at a contact (a tool held the other way round); off: world and objects.
    tool_frame: bool = True
    # contact_edges (repetitions only): unit: a repetition's force segment has its own
    # contact's edges; mapped: the template repetition's edges through the warping path.
    contact_edges: str = "unit"
    contact_force_n: float = 1.5
    contact_speed_mps: float = 0.03
    extensions: tuple[str, ...] = ()
    k_base_translation: float = 1500.0  # Kb, N/m
    k_base_rotation: float = 60.0  # Kb, Nm/rad
    k_min_translation: float = 50.0
    k_max_translation: float = 1500.0
    k_min_rotation: float = 5.0
    k_max_rotation: float = 60.0
    damping_ratio: float = 0.7
    gmm_components: int = 0  # 0: chosen by BIC among 1..gmm_max_components
    gmm_max_components: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        positive = (
            "rate_hz",
            "dtw_band",
            "variance_window_s",
            "reference_window_s",
            "mode_window_s",
            "k_base_translation",
            "k_base_rotation",
            "damping_ratio",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in (
            "bias_window_s",
            "merge_tolerance_s",
            "min_segment_s",
            "contact_force_n",
            "contact_speed_mps",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        for low, high in (
            ("k_min_translation", "k_max_translation"),
            ("k_min_rotation", "k_max_rotation"),
        ):
            if not 0.0 <= getattr(self, low) <= getattr(self, high):
                raise ValueError(f"need 0 <= {low} <= {high}")
        if self.normalisation not in ("separate", "shared"):
            raise ValueError(
                f"normalisation must be 'separate' or 'shared', got {self.normalisation!r}"
            )
        if self.mode_decision not in ("episode", "frames"):
            raise ValueError(
                f"mode_decision must be 'episode' or 'frames', got {self.mode_decision!r}"
            )
        if self.frame_choice not in ("trace", "axes"):
            raise ValueError(f"frame_choice must be 'trace' or 'axes', got {self.frame_choice!r}")
        if self.contact_edges not in ("unit", "mapped"):
            raise ValueError(
                f"contact_edges must be 'unit' or 'mapped', got {self.contact_edges!r}"
            )
        if self.repetitions not in ("auto", "off"):
            raise ValueError(f"repetitions must be 'auto' or 'off', got {self.repetitions!r}")
        unknown = set(self.extensions) - set(EXTENSIONS)
        if unknown:
            raise ValueError(f"unknown extensions {sorted(unknown)}; known: {list(EXTENSIONS)}")
        if self.gmm_components < 0 or self.gmm_max_components < 1:
            raise ValueError("gmm_components must be >= 0 and gmm_max_components >= 1")

    def frames(self, seconds: float) -> int:
        """A window in seconds as an odd number of frames (>= 1) on the resampled clock."""
        n = max(1, round(seconds * self.rate_hz))
        return n if n % 2 == 1 else n + 1

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["extensions"] = list(self.extensions)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ControlSettings:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown settings {sorted(unknown)}")
        values = dict(data)
        if "extensions" in values:
            values["extensions"] = tuple(values["extensions"])
        return cls(**values)
