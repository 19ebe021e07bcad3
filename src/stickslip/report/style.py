"""The one visual style of every figure.

Every plotting function of :mod:`stickslip.report` returns a :class:`matplotlib.figure.Figure`
and never touches pyplot's global state: figures are built from
:class:`~matplotlib.figure.Figure` directly, inside :func:`style` (the project's rc settings), so
a script or a notebook decides where a figure goes (:func:`save_figure`,
:func:`stickslip.report.figure_html`). Axes are labelled with the quantity, its symbol and its
unit, as ``"friction torque $T_{fu}$ [N m]"``.

Adding a figure: write a function that opens with ``with style():``, creates the figure with
:func:`new_figure`, takes its colours from :data:`COLORS` and labels every axis with :func:`label`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

#: The project's rc settings (applied by :func:`style`).
STYLE: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.titleweight": "bold",
    "axes.labelsize": 9.0,
    "axes.grid": True,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.axisbelow": True,
    "grid.color": "#d9d9d9",
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.6,
    "legend.fontsize": 8.0,
    "legend.frameon": False,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "figure.dpi": 100.0,
    "savefig.dpi": 150.0,
    "mathtext.fontset": "dejavusans",
}

#: Colours by role, so that the same thing has the same colour in every figure.
COLORS: dict[str, str] = {
    "upper": "#1f5fa8",  # upper disc
    "lower": "#c0392b",  # lower disc
    "static": "#404040",  # set-valued part of a friction law (omega = 0)
    "model": "#2c3e50",
    "measured": "#7f8c8d",
    "accent": "#e67e22",
}

#: Default size of a single panel [inch].
PANEL_SIZE: tuple[float, float] = (3.6, 2.8)

#: Default resolution of saved figures [dots per inch].
DPI = 150


@contextmanager
def style() -> Iterator[None]:
    """Context in which figures get the project's style (:data:`STYLE`)."""
    with mpl.rc_context(STYLE):
        yield


def new_figure(nrows: int = 1, ncols: int = 1, **subplots_kw: Any) -> tuple[Figure, np.ndarray]:
    """A constrained-layout :class:`Figure` of ``nrows x ncols`` panels of :data:`PANEL_SIZE`.

    Returns the figure and a 2-D array of its axes. Call inside :func:`style`.
    """
    width, height = PANEL_SIZE
    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **subplots_kw)
    return fig, axes


def label(quantity: str, unit: str | None = None) -> str:
    """Axis label ``"quantity [unit]"``; ``unit`` ``None`` or ``"-"`` means dimensionless."""
    if unit is None or unit in ("", "-"):
        return f"{quantity} [-]"
    return f"{quantity} [{unit}]"


def save_figure(fig: Figure, path: str | Path, dpi: float = DPI) -> Path:
    """Write ``fig`` as PNG (or the format of ``path``'s suffix); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


