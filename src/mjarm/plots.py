"""One plot style for every system: figures like a careful paper's.

Labelled axes with units, legends naming the source's symbols (C, CR, Ẋ ...), PNG at 150 dpi,
the Agg backend (headless).  Systems call :func:`new_figure` and :func:`save`.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 150
STYLE = {
    "figure.figsize": (7.0, 4.2),
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 9,
    "legend.fontsize": 8,
    "legend.frameon": False,
    "lines.linewidth": 1.3,
}
# Colours by role, the same across systems: model, real (motor / MuJoCo), command, reference.
COLORS = {"model": "#1f77b4", "motor": "#d62728", "command": "#2ca02c", "reference": "#7f7f7f",
          "x": "#1f77b4", "y": "#d62728", "z": "#2ca02c"}
AXIS_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"]


def new_figure(nrows: int = 1, ncols: int = 1, *, title: str = "", figsize=None, sharex=False):
    """A styled figure and its axes array (always 2-D: ``axes[row, col]``)."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrows, ncols, figsize=figsize or STYLE["figure.figsize"], squeeze=False,
                                 sharex=sharex, constrained_layout=True)
    if title:
        fig.suptitle(title, fontsize=10)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        for side in ("top", "right"):
            ax.spines[side].set_visible(False)
    return fig, axes


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG at :data:`DPI` and close it; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
