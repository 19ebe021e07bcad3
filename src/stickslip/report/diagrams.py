"""The figures of the bifurcation analysis (Figs. 9-12 of the paper), drawn from the files
``continuation.csv`` and ``points.json`` of a diagram (:func:`stickslip.continuation.load_diagram`)
and, for Fig. 12, ``experiment.csv``.

- :func:`plot_bifurcation_diagram` -- Fig. 9 for one parameter set (the ``bifurcation.png`` of a
  parameter set, a friction variant or a condition's identified model);
- :func:`plot_overlay` -- Figs. 10-11: the friction at the lower disc and the diagrams of
  several sets overlaid (the friction variants; the comparison of the conditions);
- :func:`plot_experiment_overlay` -- Fig. 12: a model's diagram with the experimental one.

Stable branches solid, unstable dashed (:func:`stability_runs`); the branches of a table in
the order they were followed (:func:`diagram_branches`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..model import Parameters
from ..results import EQUILIBRIUM_REGIMES, KIND_PERIODIC, VIBRATING
from .style import COLORS, new_figure, style
from .style import label as axis_label

_STABLE_STYLE = {True: "-", False: "--"}
#: Colours of the sets in an overlay: the base set first (cf. the greys of Figs. 10-11).
OVERLAY_COLORS = (COLORS["model"], COLORS["lower"], COLORS["upper"], COLORS["accent"],
                  COLORS["measured"])


def stability_runs(df: pd.DataFrame) -> list[tuple[bool, pd.DataFrame]]:
    """Consecutive rows of equal stability; neighbouring runs share their boundary row."""
    stable = df.stable.to_numpy(dtype=bool)
    out = []
    start = 0
    for i in range(1, len(df) + 1):
        if i == len(df) or stable[i] != stable[start]:
            out.append((bool(stable[start]), df.iloc[start:min(i + 1, len(df))]))
            start = i
    return out


def diagram_branches(table: pd.DataFrame) -> Iterator[tuple[str, pd.DataFrame]]:
    """``(name, rows)`` of every branch of a diagram's table, in the order of the table; the
    rows of an equilibrium branch by ``u_c``, those of a periodic branch as followed."""
    for name in dict.fromkeys(table.branch):
        df = table[table.branch == name]
        if df.kind.iloc[0] != KIND_PERIODIC:
            df = df.sort_values("u_c", kind="stable")
        yield name, df


def _draw(ax, table: pd.DataFrame, *, eq_color: str, orbit_color: str, quantity: str = "omega",
          lw: float = 1.6) -> None:
    """Every branch of ``table`` on ``ax``: ``omega_max`` (and ``omega_min`` of the orbits), or
    the periods of the orbits (``quantity="period"``); stable solid, unstable dashed."""
    for _, df in diagram_branches(table):
        periodic = df.kind.iloc[0] == KIND_PERIODIC
        if quantity == "period" and not periodic:
            continue
        color = orbit_color if periodic else eq_color
        for stable, run in stability_runs(df):
            style_kw = {"color": color, "linestyle": _STABLE_STYLE[stable], "linewidth": lw}
            if quantity == "period":
                ax.plot(run.u_c, run.period, **style_kw)
                continue
            ax.plot(run.u_c, run.omega_max, **style_kw)
            if periodic:
                ax.plot(run.u_c, run.omega_min, **style_kw)


def _period_axis(ax, *tables: pd.DataFrame) -> None:
    """A log scale when the periods span more than a decade (they diverge at an end of a
    stick-slip branch); a note on an empty panel."""
    periods = np.concatenate([t.period[t.kind == KIND_PERIODIC].to_numpy() for t in tables])
    periods = periods[np.isfinite(periods) & (periods > 0)]
    if periods.size == 0:
        ax.text(0.5, 0.5, "no periodic orbits", transform=ax.transAxes, ha="center",
                va="center", color=COLORS["measured"])
    elif periods.max() > 10.0 * periods.min():
        ax.set_yscale("log")


def _mark_points(ax, points: Mapping[str, Any], keys: str = "ABCDE", suffix: str = "",
                 color: str = "black", xlim: tuple[float, float] | None = None) -> None:
    """The labelled points ``keys`` of ``points.json`` (those inside ``xlim``), annotated."""
    for key in keys:
        entry = points.get(key) or {}
        u, w = entry.get("u_c"), entry.get("omega_l")
        if u is None or w is None or (xlim is not None and not xlim[0] <= u <= xlim[1]):
            continue
        ax.plot([u], [w], marker="o", markersize=4, color=color, linestyle="none", zorder=5)
        ax.annotate(key + suffix, (u, w), textcoords="offset points", xytext=(4, 4),
                    fontsize=8, fontweight="bold", color=color)


def _legend_handles(ax, colors: Mapping[str, str]) -> list[Line2D]:
    """Legend entries: a line per colour, and the line styles of stable and unstable."""
    handles = [Line2D([], [], color=c, label=lab) for lab, c in colors.items()]
    handles += [Line2D([], [], color="black", linestyle="-", label="stable"),
                Line2D([], [], color="black", linestyle="--", label="unstable")]
    return handles


def _zoom_window(points: Mapping[str, Any]) -> tuple[float, float] | None:
    """The voltages around A, B and D (Fig. 9b); None with fewer than two of them."""
    us = [points.get(k, {}).get("u_c") for k in "ABD"]
    us = [u for u in us if u is not None]
    if len(us) < 2:
        return None
    lo, hi = min(us), max(us)
    pad = 0.3 * (hi - lo) + 1e-4
    return lo - pad, hi + pad


def plot_bifurcation_diagram(table: pd.DataFrame, points: Mapping[str, Any], title: str = ""
                             ) -> Figure:
    """Fig. 9 of the paper for one parameter set: (a) the bifurcation diagram, max and min of
    ``omega_l`` over each orbit and ``omega_eq`` of the equilibria against ``u_c`` (stable
    solid, unstable dashed, points A-E marked); (b) its part around A, B and D (the paper's
    Fig. 9b); (c) the period of the orbits."""
    with style():
        fig, axes = new_figure(1, 3)
        ax_full, ax_zoom, ax_period = axes[0]
        colors = {"equilibria": COLORS["model"], "periodic orbits": COLORS["lower"]}
        for ax in (ax_full, ax_zoom):
            _draw(ax, table, eq_color=colors["equilibria"], orbit_color=colors["periodic orbits"])
            ax.set_xlabel(axis_label("input voltage $u_c$", "V"))
            ax.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        window = _zoom_window(points)
        _mark_points(ax_full, points, keys="CE" if window is not None else "ABCDE")
        ax_full.set_title("(a) bifurcation diagram", loc="left")
        if window is not None:
            ax_zoom.set_xlim(*window)
            inside = table[(table.u_c >= window[0]) & (table.u_c <= window[1])]
            top = float(np.nanmax(inside[["omega_max"]].to_numpy())) if len(inside) else 1.0
            ax_zoom.set_ylim(-0.05 * top, 1.15 * top)
            _mark_points(ax_zoom, points, xlim=window)
        ax_zoom.set_title("(b) around A, B and D", loc="left")
        _draw(ax_period, table, eq_color=colors["equilibria"],
              orbit_color=colors["periodic orbits"], quantity="period")
        for key in "BC":
            entry = points.get(key) or {}
            if entry.get("u_c") is not None and entry.get("period") is not None:
                ax_period.plot([entry["u_c"]], [entry["period"]], "o", color="black",
                               markersize=4)
                ax_period.annotate(key, (entry["u_c"], entry["period"]),
                                   textcoords="offset points", xytext=(4, 4), fontsize=8,
                                   fontweight="bold")
        _period_axis(ax_period, table)
        ax_period.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_period.set_ylabel(axis_label("period $T$", "s"))
        ax_period.set_title("(c) period of the orbits", loc="left")
        fig.legend(handles=_legend_handles(ax_full, colors), loc="outside lower center",
                   ncols=4)
        fig.suptitle(title or f"Bifurcation diagram, parameter set "
                     f"'{points.get('parameter_set', '')}' (cf. Fig. 9)")
    return fig


def plot_overlay(diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
                 params: Mapping[str, Parameters], title: str = "",
                 omega_max: float = 15.0) -> Figure:
    """Figs. 10-11: (a) the lower-disc friction ``T_fl(omega_l)``, ``omega_l > 0``, of every
    set; (b) their bifurcation diagrams overlaid (E, E', E'', ... marked), (c) periods.
    The first set is the base (drawn first, in :data:`OVERLAY_COLORS` order)."""
    with style():
        fig, axes = new_figure(1, 3)
        ax_f, ax_d, ax_p = axes[0]
        omega = np.linspace(1e-6, omega_max, 600)
        colors = {}
        for i, (name, (table, points)) in enumerate(diagrams.items()):
            color = OVERLAY_COLORS[i % len(OVERLAY_COLORS)]
            colors[name] = color
            law = params[name].lower_friction
            ax_f.plot(omega, law.T_c(omega), color=color)
            _draw(ax_d, table, eq_color=color, orbit_color=color, lw=1.3)
            _draw(ax_p, table, eq_color=color, orbit_color=color, quantity="period", lw=1.3)
            _mark_points(ax_d, points, keys="E", suffix="'" * i, color=color)
        ax_f.set_xlabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_f.set_ylabel(axis_label("friction torque $T_{fl}$", "N m"))
        ax_f.set_title("(a) friction at the lower disc", loc="left")
        ax_d.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_d.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_d.set_title("(b) bifurcation diagrams", loc="left")
        _period_axis(ax_p, *(table for table, _ in diagrams.values()))
        ax_p.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_p.set_ylabel(axis_label("period $T$", "s"))
        ax_p.set_title("(c) periods", loc="left")
        fig.legend(handles=_legend_handles(ax_d, colors), loc="outside lower center",
                   ncols=len(colors) + 2)
        if title:
            fig.suptitle(title)
    return fig


def plot_experiment_overlay(table: pd.DataFrame, points: Mapping[str, Any],
                            experiment: pd.DataFrame, title: str = "") -> Figure:
    """Fig. 12: the numerical diagram of a model (lines) with the experimental one (markers:
    ``x`` the mean velocity of runs at constant velocity, ``o`` the mean maxima and minima of
    vibrating runs; ``experiment.csv`` of the experiment stage); (b) the periods."""
    with style():
        fig, axes = new_figure(1, 2)
        ax_d, ax_p = axes[0]
        _draw(ax_d, table, eq_color=COLORS["model"], orbit_color=COLORS["lower"])
        _mark_points(ax_d, points, keys="CE")
        _draw(ax_p, table, eq_color=COLORS["model"], orbit_color=COLORS["lower"],
              quantity="period")
        regime = experiment["regime"].fillna("").astype(str)
        eq = experiment[regime.isin(EQUILIBRIUM_REGIMES)]
        vib = experiment[regime.isin(VIBRATING)]
        mk = {"color": COLORS["measured"], "linestyle": "none"}
        ax_d.plot(eq.u_c, eq.omega_mean, marker="x", markersize=5, label="experiment: constant "
                  "velocity", **mk)
        ax_d.plot(vib.u_c, vib.omega_max, marker="o", markersize=4, fillstyle="none",
                  label="experiment: vibration (max, min)", **mk)
        ax_d.plot(vib.u_c, vib.omega_min, marker="o", markersize=4, fillstyle="none", **mk)
        ax_p.plot(vib.u_c, vib.period, marker="o", markersize=4, fillstyle="none", **mk)
        _period_axis(ax_p, table)
        for ax in (ax_d, ax_p):
            ax.set_xlabel(axis_label("input voltage $u_c$", "V"))
        ax_d.set_ylabel(axis_label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax_p.set_ylabel(axis_label("period $T$", "s"))
        ax_d.set_title("(a) numerical and experimental diagram", loc="left")
        ax_p.set_title("(b) periods", loc="left")
        handles = _legend_handles(ax_d, {"model: equilibria": COLORS["model"],
                                         "model: periodic orbits": COLORS["lower"]})
        handles += ax_d.get_legend_handles_labels()[0]
        fig.legend(handles=handles, loc="outside lower center", ncols=3)
        fig.suptitle(title or "Numerical and experimental bifurcation diagram (cf. Fig. 12)")
    return fig
