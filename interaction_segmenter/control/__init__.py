"""Controller selection and stiffness from kinesthetic demonstrations (method 3).

The variance criterion (after Ureche et al.): demonstrations are resampled onto one clock,
aligned by banded DTW to the medoid demonstration, and their parameters per reference frame
(distance, position, force, extensions) compared: C = Var*_win - Var*_trial. The criterion picks
the reference frame and, per axis, position vs force; their changes are the segmentation
points; lambda = C(P) - C(F) gives the stiffness profile Kd = Kb * lambda*.
"""

from interaction_segmenter.control.demo import (
    DemoFrames,
    DemoInput,
    DemoInputError,
    PoseStream,
    VectorStream,
    resample_demo,
)
from interaction_segmenter.control.learn import Learned, learn
from interaction_segmenter.control.segmentation import Segment, Segmentation
from interaction_segmenter.control.settings import ControlSettings

__all__ = [
    "ControlSettings",
    "DemoFrames",
    "DemoInput",
    "DemoInputError",
    "Learned",
    "PoseStream",
    "Segment",
    "Segmentation",
    "VectorStream",
    "learn",
    "resample_demo",
]
