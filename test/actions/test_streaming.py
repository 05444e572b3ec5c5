"""The sliding-window segmenter against batch runs of the same windows."""

from __future__ import annotations

import numpy as np
from support.glove_features import labelled

from interaction_segmenter.actions import clm
from interaction_segmenter.actions.dynamics import energy
from interaction_segmenter.actions.layers import permutation_accuracy


def model_and_sequence() -> tuple[clm.ClmModel, object]:
    train = labelled(1, "person_a")
    model = clm.train([train], clm.ClmSettings(prototypes=60))
    return model, labelled(32, "person_b")[0]


def test_window_matrix_equals_batch_and_final_solve_matches_offline() -> None:
    model, features = model_and_sequence()
    lateral = model.lateral()
    sliding = clm.StreamingSegmenter(model, window=120, every=7)
    for start in range(0, features.n_frames, 5):
        sliding.push(features.window(start, min(start + 5, features.n_frames)))
        if sliding.last is not None and len(sliding._f):
            first = sliding.first_frame
            n = len(sliding._f)
            window = features.window(first, first + n)
            # The window's own units until it was full once, then those kept (`SequenceNorm`).
            scaled = model.scaling.apply(window, sliding._norm_used)
            batch = lateral.matrix(scaled, window.evidence)
            np.testing.assert_array_equal(sliding._f, batch)
    assert sliding.first_frame > 0  # the window slid
    assert sliding._norm is not None  # and its units were kept once it was full

    whole = clm.StreamingSegmenter(model, window=features.n_frames + 10, every=10)
    for start in range(0, features.n_frames, 3):
        whole.push(features.window(start, min(start + 3, features.n_frames)))
    final = whole.solve_now(final=True)
    assert final is not None
    offline = clm.segment(model, features)
    agreement = permutation_accuracy(
        final.winners, [str(w) for w in offline.winners], model.n_layers
    )
    assert agreement >= 0.97
    # The live state is never worse in E than the offline one by more than rounding.
    assert (
        energy(final.result.support, final.winners)
        >= energy(offline.result.support, offline.winners) - 1e-6
    )


def test_layer_ids_stay_stable_between_windows() -> None:
    model, features = model_and_sequence()
    sliding = clm.StreamingSegmenter(model, window=200, every=10)
    previous: tuple[int, np.ndarray] | None = None
    kept = []
    for start in range(0, features.n_frames, 10):
        result = sliding.push(features.window(start, min(start + 10, features.n_frames)))
        if result is None:
            continue
        if previous is not None:
            first_before, winners_before = previous
            shift = sliding.first_frame - first_before
            overlap = len(winners_before) - shift
            if overlap > 20:
                same = winners_before[shift:] == result.winners[:overlap]
                kept.append(same.mean())
        previous = (sliding.first_frame, result.winners.copy())
    assert kept and np.mean(kept) >= 0.95
