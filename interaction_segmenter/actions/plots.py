"""segments.png: the features over time with the segments coloured (and the labels if given)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from interaction_segmenter.actions.clm import Segmentation
from interaction_segmenter.actions.features import ActionFeatures
from interaction_segmenter.io.outputs import atomic_path


def _band(ax: plt.Axes, times: np.ndarray, labels: Sequence[str], colours: dict[str, Any]) -> None:
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            ax.axvspan(times[start], times[i - 1], color=colours[labels[start]], lw=0)
            start = i
    ax.set_yticks([])


def plot_segments(
    path: Path,
    features: ActionFeatures,
    segmentation: Segmentation,
    labels: Sequence[str] | None = None,
) -> None:
    names = sorted(set(segmentation.labels) | set(labels or []))
    cmap = plt.get_cmap("tab10")
    colours = {name: cmap(i % 10) for i, name in enumerate(names)}
    t = features.times - features.times[0]
    rows = 3 if labels is not None else 2
    fig, axes = plt.subplots(
        rows, 1, figsize=(11, 5.5), sharex=True, gridspec_kw={"height_ratios": [4, 1, 1][:rows]}
    )
    for column in range(features.values.shape[1] - 1):
        values = features.values[:, column]
        spread = np.std(values) or 1.0
        axes[0].plot(
            t, (values - values.mean()) / spread + 0 * column, lw=0.8, label=features.names[column]
        )
    axes[0].legend(fontsize=6, ncol=3, loc="upper right")
    axes[0].set_ylabel("features (standardised)")
    _band(axes[1], t, segmentation.labels, colours)
    axes[1].set_ylabel("CLM", rotation=0, ha="right")
    if labels is not None:
        _band(axes[2], t, labels, colours)
        axes[2].set_ylabel("labels", rotation=0, ha="right")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[n]) for n in names]
    axes[1].legend(handles, names, fontsize=7, ncol=len(names), loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=90, format="png")
    plt.close(fig)
