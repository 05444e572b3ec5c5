"""Peers of the CLM on the same features: the paper's feed-forward network and a Gaussian HMM.

* `train_ffnn`: scikit-learn `MLPClassifier`, one hidden layer of 9 units, plain stochastic
  gradient descent (backprop) with learning rate 0.2 and weight decay (L2) 0.005 as in
  Pardowitz et al.; inputs are the CLM's scaled features without the frame index.
  ``protocol="paper"``: 10 000 episodes, one frame per update (the paper's training length),
  no stopping rule; ``"ours"``: mini-batches of 200 frames, at most 500 epochs, stopped when
  the training loss no longer falls (scikit-learn's tolerance).
* `hmm_states`: an unsupervised `hmmlearn.hmm.GaussianHMM` (one state per label, diagonal
  covariances) fitted on the sequence itself; scored after the optimal state -> label mapping.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPClassifier

FloatArray = NDArray[np.float64]


def _inputs(scaled: FloatArray) -> FloatArray:
    return np.asarray(scaled[:, :-1], dtype=float)


PAPER_EPISODES = 10_000
FfnnProtocol = Literal["paper", "ours"]


def train_ffnn(
    scaled: FloatArray, labels: Sequence[str], seed: int = 0, protocol: FfnnProtocol = "ours"
) -> MLPClassifier:
    common: dict[str, Any] = {
        "hidden_layer_sizes": (9,),
        "solver": "sgd",
        "learning_rate_init": 0.2,
        "alpha": 0.005,
        "momentum": 0.0,
        "random_state": seed,
    }
    if protocol == "paper":
        epochs = max(1, math.ceil(PAPER_EPISODES / max(1, len(scaled))))
        network = MLPClassifier(
            **common, batch_size=1, max_iter=epochs, tol=0.0, n_iter_no_change=epochs + 1
        )
    else:
        network = MLPClassifier(**common, max_iter=500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        network.fit(_inputs(scaled), list(labels))
    return network


def ffnn_labels(network: MLPClassifier, scaled: FloatArray) -> list[str]:
    return [str(label) for label in network.predict(_inputs(scaled))]


def hmm_states(scaled: FloatArray, n_states: int, seed: int = 0) -> NDArray[np.intp]:
    from hmmlearn.hmm import GaussianHMM  # imported here: only the evaluation needs it

    model = GaussianHMM(n_components=n_states, covariance_type="diag", n_iter=50, random_state=seed)
    inputs = _inputs(scaled)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.fit(inputs)
    return np.asarray(model.predict(inputs), dtype=np.intp)
