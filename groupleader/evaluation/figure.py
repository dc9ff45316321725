"""Figure for a paper: per-video accuracy bars (Table 2's last column, with both averages) and
the pooled role confusion matrix of each variant. Drawn with matplotlib's object API on the Agg
canvas, so no GUI backend and no global pyplot state is touched."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from groupleader.evaluation.metrics import VideoEvaluation
from groupleader.evaluation.report import ACTUAL, GENERAL, table2


def draw(variants: dict[str, Sequence[VideoEvaluation]]):
    """A matplotlib Figure: accuracy bars grouped by video, one confusion panel per variant."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    labels = list(variants)
    fig = Figure(figsize=(6 + 3.2 * len(labels), 4.2), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 1 + len(labels), width_ratios=[2.2] + [1] * len(labels))
    ax = fig.add_subplot(grid[0, 0])
    tables = {label: table2(variants[label]).df for label in labels}
    videos = [v for v in tables[labels[0]].index if v not in (GENERAL, ACTUAL)]
    for t in tables.values():
        videos += [v for v in t.index if v not in (GENERAL, ACTUAL) and v not in videos]
    x = np.arange(len(videos))
    width = min(0.8 / len(labels), 0.3 if len(videos) == 1 else 1.0)
    for k, label in enumerate(labels):
        acc = tables[label]["Accuracy (%)"].reindex(videos).to_numpy(dtype=float)
        bars = ax.bar(x - 0.4 + width * (k + 0.5), np.nan_to_num(acc), width, label=label)
        colour = bars.patches[0].get_facecolor() if bars.patches else None
        ax.axhline(tables[label].loc[GENERAL, "Accuracy (%)"], color=colour, ls="--", lw=1)
        ax.axhline(tables[label].loc[ACTUAL, "Accuracy (%)"], color=colour, ls=":", lw=1)
    ax.set_xticks(x, videos, rotation=30, ha="right")
    ax.set_xlim(-0.75, len(videos) - 0.25)
    ax.set_ylim(0, 100)
    ax.set_ylabel("Accuracy (%)")
    ax.set_title("Categorization accuracy (dashed: general, dotted: actual average)", fontsize=9)
    if len(labels) > 1:
        ax.legend(fontsize=8)
    for k, label in enumerate(labels):
        evs = list(variants[label])
        conf = sum((ev.confusion for ev in evs[1:]), evs[0].confusion.copy())
        cax = fig.add_subplot(grid[0, 1 + k])
        m = conf.to_numpy(dtype=float)
        cax.imshow(m, cmap="Blues")
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                if i == m.shape[0] - 1 and j == m.shape[1] - 1:
                    continue
                cax.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=8,
                         color="white" if m[i, j] > m.max() / 2 else "black")
        names = [str(c) for c in conf.columns]
        cax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=8)
        cax.set_yticks(range(len(names)), list(conf.index), fontsize=8)
        cax.set_xlabel("predicted (none = missed)", fontsize=8)
        cax.set_ylabel("true (none = false positive)", fontsize=8)
        cax.set_title(label if len(labels) > 1 else "Role confusion", fontsize=9)
    return fig


def write_figure(path: str | Path, variants: dict[str, Sequence[VideoEvaluation]]) -> Path:
    """Save :func:`draw` as PNG via a temporary name in the same folder, then rename."""
    path = Path(path)
    fig = draw(variants)
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, format="png")
        os.chmod(tmp, 0o644)  # mkstemp makes 0600
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
