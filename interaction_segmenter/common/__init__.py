"""Shared room: the plain data every method works on, and the small rules they share.

Scenes and samples (`types`), the frame clock (`frames`) and frame assembly
(`frame_stream`), the one stamp conversion (`stamps`), per-frame flags <-> intervals
(`intervals`), parameter tables and their validation (`params`), the shipped files' location
(`paths`) and the user-facing errors (`errors`). It imports nothing else of the package, so
every other room may use it.
"""

from interaction_segmenter.common.errors import (
    FileFormatError,
    FileFormatWarning,
    UserFacingError,
    field_error,
    load_json_file,
    read_text_file,
)
from interaction_segmenter.common.frame_stream import Frame, FrameAssembler, tracks_from_frames
from interaction_segmenter.common.frames import (
    FrameClock,
    clean_pose_samples,
    tracks_from_samples,
)
from interaction_segmenter.common.intervals import intervals_to_states, states_to_intervals
from interaction_segmenter.common.params import Param, ParameterError, load_params_file, validate
from interaction_segmenter.common.stamps import (
    NS_PER_S,
    scalar_stamp,
    seconds_to_nanoseconds,
    seconds_to_stamp,
    split_nanoseconds,
    stamp_seconds,
)
from interaction_segmenter.common.types import (
    BodySamples,
    BoolArray,
    ConstraintEstimate,
    FloatArray,
    PairPhases,
    PoseTracks,
    Recording,
    Results,
    Scene,
    StreamSamples,
)

__all__ = [
    "NS_PER_S",
    "BodySamples",
    "BoolArray",
    "ConstraintEstimate",
    "FileFormatError",
    "FileFormatWarning",
    "FloatArray",
    "Frame",
    "FrameAssembler",
    "FrameClock",
    "PairPhases",
    "Param",
    "ParameterError",
    "PoseTracks",
    "Recording",
    "Results",
    "Scene",
    "StreamSamples",
    "UserFacingError",
    "clean_pose_samples",
    "field_error",
    "intervals_to_states",
    "load_json_file",
    "load_params_file",
    "read_text_file",
    "scalar_stamp",
    "seconds_to_nanoseconds",
    "seconds_to_stamp",
    "split_nanoseconds",
    "stamp_seconds",
    "states_to_intervals",
    "tracks_from_frames",
    "tracks_from_samples",
    "validate",
]
