"""One plot style for every system: figures like a careful paper's.

Labelled axes with units, legends naming the source's symbols (C, CR, Ẋ ...), PNG at 150 dpi,
the Agg backend (headless).  Systems call :func:`new_figure` and :func:`save`.  pyplot is imported at
the first figure, not with this module (it costs ~1 s, and ``mjarm --help`` or a run without plots
draws nothing).
"""
from __future__ import annotations

import numbers
import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")   # for whatever imports pyplot before the first figure here


def _pyplot():
    """matplotlib.pyplot on the Agg backend (headless), imported on first use."""
    import matplotlib
    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt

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


MAX_AXES = 100     # rows (and columns) of one figure: a bound against typos, not a style (the figures use <= 5x2)
MAX_INCHES = 100.0  # width / height [in]: the same kind of bound (the figures are <= 10 in)


def _check_figsize(figsize) -> None:
    from .errors import ParameterError
    allowed = f"None or (width, height) in inches, each a finite number in (0, {MAX_INCHES:g}]"
    try:
        w, h = figsize
    except (TypeError, ValueError):
        raise ParameterError("figsize", figsize, allowed) from None
    for x in (w, h):
        if isinstance(x, bool) or not isinstance(x, numbers.Real) or not 0.0 < x <= MAX_INCHES:
            raise ParameterError("figsize", figsize, allowed)       # NaN fails 0 < x too


def new_figure(nrows: int = 1, ncols: int = 1, *, title: str = "", figsize=None, sharex=False):
    """A styled figure and its axes array (always 2-D: ``axes[row, col]``)."""
    from .errors import check_count
    check_count("nrows", nrows, lo=1, hi=MAX_AXES, what="rows of axes")
    check_count("ncols", ncols, lo=1, hi=MAX_AXES, what="columns of axes")
    if figsize is not None:
        _check_figsize(figsize)
    plt = _pyplot()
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


def new_figure_3d(*, title: str = "", figsize=(7.0, 5.0)):
    """A styled figure with one 3-D axes (a surface over two parameters), and the axes."""
    _check_figsize(figsize)
    plt = _pyplot()
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=figsize)
        ax = fig.add_subplot(111, projection="3d")
    if title:
        ax.set_title(title, fontsize=9)
    return fig, ax


def save(fig, path: str | Path) -> Path:
    """Write ``fig`` as PNG at :data:`DPI` and close it; returns the path (``*.png``; its folder is
    created).  A path that is not a ``.png`` file, or whose folder cannot be created or written, is a
    ParameterError (the figure is closed either way)."""
    from matplotlib.figure import Figure

    from .errors import ParameterError, check_output_file
    if not isinstance(fig, Figure):
        raise ParameterError("fig", fig, "a matplotlib Figure (from new_figure)")
    try:
        path = check_output_file("path", path, ".png", "PNG figure")   # no suffix: matplotlib wrote <path>.png
        try:
            fig.savefig(path, dpi=DPI)
        except OSError as exc:
            raise ParameterError("path", str(path), f"a writable file path ({exc.strerror or exc})") from None
    finally:
        _pyplot().close(fig)
    return path
