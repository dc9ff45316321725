"""Figure for a paper: per-video accuracy bars (Table 2's last column, with both averages as
labelled lines) and the pooled role confusion matrix of each variant, titled with the role logic,
sampling rate and parameter hash scored; PNG or PDF. Drawn with matplotlib's object API on the Agg
canvas, so no GUI backend and no global pyplot state is touched."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from groupleader.evaluation.metrics import VideoEvaluation
from groupleader.evaluation.report import ACTUAL, GENERAL, provenance_line, table2

#: Formats ``write_figure`` writes, by the path's suffix.
FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


def draw(variants: dict[str, Sequence[VideoEvaluation]]):
    """A matplotlib Figure: accuracy bars grouped by video, one confusion panel per variant."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    labels = list(variants)
    fig = Figure(figsize=(6 + 3.2 * len(labels), 4.8), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 1 + len(labels), width_ratios=[2.2] + [1] * len(labels))
    ax = fig.add_subplot(grid[0, 0])
    tables = {label: table2(variants[label]).df for label in labels}
    videos = [v for v in tables[labels[0]].index if v not in (GENERAL, ACTUAL)]
    for t in tables.values():
        videos += [v for v in t.index if v not in (GENERAL, ACTUAL) and v not in videos]
    x = np.arange(len(videos))
    width = min(0.8 / len(labels), 0.3 if len(videos) == 1 else 1.0)
    handles = []  # legend order: each variant's bars, then its two averages
    for k, label in enumerate(labels):
        acc = tables[label]["Accuracy (%)"].reindex(videos).to_numpy(dtype=float)
        name = _mode_label(label, variants[label])
        bars = ax.bar(x - 0.4 + width * (k + 0.5), np.nan_to_num(acc), width, label=name)
        colour = bars.patches[0].get_facecolor() if bars.patches else None
        for bar, value in zip(bars.patches, acc):
            if np.isfinite(value):  # the value on the bar: 100 % stays readable inside the axes
                ax.text(bar.get_x() + bar.get_width() / 2, value + 1, f"{value:.1f}", ha="center", va="bottom",
                        fontsize=6)
        general = tables[label].loc[GENERAL, "Accuracy (%)"]
        actual = tables[label].loc[ACTUAL, "Accuracy (%)"]
        prefix = f"{label or name}: " if len(labels) > 1 else ""
        handles += [bars,
                    ax.axhline(general, color=colour, ls="--", lw=1, label=f"{prefix}general average {general:.1f} %"),
                    ax.axhline(actual, color=colour, ls=":", lw=1.4, label=f"{prefix}actual average {actual:.1f} %")]
    ax.set_xticks(x, videos, rotation=30, ha="right")
    ax.set_xlim(-0.75, len(videos) - 0.25)
    # headroom above 100 % so a perfect bar, its value and the legend stay inside the axes
    ax.set_ylim(0, 128)
    ax.set_yticks(range(0, 101, 20))
    ax.set_ylabel("Accuracy (%)")
    ax.set_title("Categorization accuracy per sequence (paper 6.3)", fontsize=9)
    # one legend column per variant (its bars, dashed general and dotted actual average), or one row
    ax.legend(handles=handles, fontsize=7, loc="upper center", ncol=3 if len(labels) == 1 else len(labels),
              frameon=False)
    fig.suptitle(_caption(variants), fontsize=7, wrap=True)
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
        cax.set_title(f"Role confusion, {_mode_label(label, evs)}", fontsize=9)
    return fig


def _mode_label(label: str, evals: Sequence[VideoEvaluation]) -> str:
    """A variant's legend name: its label and role logic ('ours' when there is one variant)."""
    modes = sorted({(ev.provenance.mode if ev.provenance else None) or "unknown" for ev in evals})
    mode = "/".join(modes)
    if not label or label == mode:
        return f"role logic {mode}"
    return f"{label} (role logic {mode})"


def _caption(variants: dict[str, Sequence[VideoEvaluation]]) -> str:
    """The provenance lines (role logic, sampling rate, parameter hash) of every variant."""
    return "\n".join(provenance_line(evals, label) for label, evals in variants.items())


def write_figure(path: str | Path, variants: dict[str, Sequence[VideoEvaluation]]) -> Path:
    """Save :func:`draw` via a temporary name in the same folder, then rename; the format is the
    path's suffix (:data:`FIGURE_FORMATS`; PNG for any other)."""
    path = Path(path)
    fmt = FIGURE_FORMATS.get(path.suffix.lower(), "png")
    fig = draw(variants)
    fd, tmp = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.", suffix=f".{fmt}")
    os.close(fd)
    try:
        # a fixed creation date, so the same evaluation gives the same PDF bytes
        fig.savefig(tmp, format=fmt, metadata={"CreationDate": None} if fmt == "pdf" else None)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
