"""Interaction phases and constraints (method 1: the pair-wise CRF of Baisero et al.).

Algorithms (`features`, `crf`, `voting`, `constraints`, `constraint_timeline`, `layout`,
`model`, `tracker` = streaming, `analysis` = batch, `stillness` (still hands), `training` with
`hand_labels` (latent finger labels from hand-level labels), `scoring`), its files
(`model_file`, `results_bag` = results.mcap, `foxglove_layout`), messages (`messages`,
`constraint_messages`, `frame_outputs`, `live_results`, `visualization`), text and plots
(`reporting`, `plots`), node settings (`settings`) and the live node (`node`, rclpy) with
its output recorder (`recorder`, rclpy). Imports `common` and `io`; never another method.
The re-exports below are the pure API (no rclpy).
"""

from interaction_segmenter.phases.analysis import PhaseTrace, analyze_tracks
from interaction_segmenter.phases.crf import CrfParameters, filter_and_smooth
from interaction_segmenter.phases.crf_training import train
from interaction_segmenter.phases.hand_labels import constrained_finger_labels, training_targets
from interaction_segmenter.phases.layout import PairLayout
from interaction_segmenter.phases.model import PAIR_KINDS, AttachmentSettings, InteractionModel
from interaction_segmenter.phases.model_file import default_model_path, load_model, save_model
from interaction_segmenter.phases.scoring import evaluate_results
from interaction_segmenter.phases.stillness import (
    StillnessGate,
    StillnessSettings,
    gate_still_phases,
)
from interaction_segmenter.phases.tracker import FrameResult, InteractionTracker
from interaction_segmenter.phases.training import TrainingRecording, train_model

__all__ = [
    "PAIR_KINDS",
    "AttachmentSettings",
    "CrfParameters",
    "FrameResult",
    "InteractionModel",
    "InteractionTracker",
    "PairLayout",
    "PhaseTrace",
    "StillnessGate",
    "StillnessSettings",
    "TrainingRecording",
    "analyze_tracks",
    "constrained_finger_labels",
    "default_model_path",
    "evaluate_results",
    "filter_and_smooth",
    "gate_still_phases",
    "load_model",
    "save_model",
    "train",
    "train_model",
    "training_targets",
]
