"""Action segmentation with a Competitive Layer Model (method 2; Pardowitz et al. 2008).

Features per glove frame (`features`), interactions learned from labelled frames through
prototypes (`interactions`), CLM dynamics (`dynamics`), layer names and scores (`layers`),
training / segmenting / the streaming segmenter (`clm`), file formats (`files`), the FFNN and
HMM peers (`baselines`), and glue to bags (`recording`), messages and plots. docs/clm.md
describes the method as implemented.
"""

from interaction_segmenter.actions.clm import (
    ClmModel,
    ClmSettings,
    Segmentation,
    StreamingSegmenter,
    segment,
    train,
)
from interaction_segmenter.actions.dynamics import solve_async, solve_blocked, solve_euler
from interaction_segmenter.actions.features import (
    ActionFeatures,
    FeatureScaling,
    FeatureStream,
    compute_features,
)
from interaction_segmenter.actions.files import load_model, read_labels, save_model

__all__ = [
    "ActionFeatures",
    "ClmModel",
    "ClmSettings",
    "FeatureScaling",
    "FeatureStream",
    "Segmentation",
    "StreamingSegmenter",
    "compute_features",
    "load_model",
    "read_labels",
    "save_model",
    "segment",
    "solve_async",
    "solve_blocked",
    "solve_euler",
    "train",
]
