"""The report's experiment: the measured bifurcation diagram (cf. Fig. 12a), the periods
(Fig. 12b), the time series (Fig. 13) and the "Experimental bifurcation diagrams" section, each
built from the experiment's result files only (``experiment.csv``, ``experiment_summary.json``,
``experiment_timeseries.csv``: :mod:`stickslip.experiment`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..experiment import extrapolated_mask, voltage_grid
from ..results import STARTS, VIBRATING
from .html import Section, details, figure_html, html_table, paragraph, slug
from .style import COLORS, label, new_figure, style

__all__ = ["START_COLORS", "START_LABELS", "experiment_section", "plot_measured_diagram",
           "plot_periods", "plot_timeseries"]

#: One colour and one name per start of a run.
START_COLORS: dict[str, str] = {"rest": COLORS["model"], "spun_up": COLORS["accent"]}
START_LABELS: dict[str, str] = {"rest": "from rest", "spun_up": "spun up"}


def _step(grid: Sequence[float]) -> float:
    """The smallest spacing of the ``u_c`` grid [V] (0.1 V for a single voltage)."""
    return float(np.min(np.diff(grid))) if len(grid) > 1 else 0.1


def _offsets(grid: Sequence[float]) -> dict[str, float]:
    """Small horizontal shifts [V] that keep the two starts' markers apart."""
    return {"rest": -0.12 * _step(grid), "spun_up": 0.12 * _step(grid)}


def _mark_summary(ax: Any, summary: Mapping[str, Any], grid: Sequence[float]) -> None:
    """Shade the co-existence interval and the bracket of the vibration-free boundary."""
    coex = summary.get("coexistence", {})
    if coex.get("value"):
        lo, hi = coex["value"]
        pad = 0.25 * _step(grid)
        ax.axvspan(lo - pad, hi + pad, color=COLORS["accent"], alpha=0.12, lw=0,
                   label="co-existence observed")
    nov = summary.get("no_vibration_above", {})
    if nov.get("value") is not None:
        ax.axvspan(nov["lower_bound"], nov["upper_bound"], color=COLORS["static"], alpha=0.10,
                   lw=0, label="no vibration above (bracket)")


def _against_voltage(table: pd.DataFrame, summary: Mapping[str, Any] | None, height: float
                     ) -> tuple[Figure, Any, list[float], dict[str, float]]:
    """A figure of one axes over the ``u_c`` grid of ``table`` (``height`` [in]), with the
    summary's brackets shaded: the figure, the axes, the grid and the starts' offsets."""
    grid = voltage_grid(table) if not table.empty else [0.0]
    fig, axes = new_figure(1, 1)
    fig.set_size_inches(6.4, height)
    ax = axes[0, 0]
    _mark_summary(ax, summary or {}, grid)
    return fig, ax, grid, _offsets(grid)


def plot_measured_diagram(table: pd.DataFrame, summary: Mapping[str, Any] | None = None,
                 title: str = "") -> Figure:
    """The measured bifurcation diagram (cf. Fig. 12a): ``x`` the mean ``omega_l`` of equilibria
    (stuck ones at 0), ``o`` the mean maxima and minima of cycles (filled: stick-slip), one
    colour per start; hollow diamonds and squares for extrapolated equilibria and cycles; ``?``
    at the bottom for runs that did not settle."""
    with style():
        fig, ax, grid, shift = _against_voltage(table, summary, 4.2)
        top = np.nanmax(np.r_[table["omega_max"].to_numpy(float),
                              table["omega_mean"].to_numpy(float), 1.0])
        for start in STARTS:
            rows = table[table["start"] == start]
            if rows.empty:
                continue
            color, x = START_COLORS[start], rows["u_c"].to_numpy(float) + shift[start]
            name = START_LABELS[start]
            extra = extrapolated_mask(rows).to_numpy()
            eq = rows["regime"].isin(("equilibrium", "stuck")).to_numpy()
            ax.plot(x[eq & ~extra], rows["omega_mean"][eq & ~extra], "x", color=color, ms=6,
                    mew=1.4, label=f"equilibrium, {name}")
            if (eq & extra).any():
                ax.plot(x[eq & extra], rows["omega_mean"][eq & extra], "D", mfc="none",
                        mec=color, ms=5, label=f"equilibrium (extrapolated), {name}")
            for regime, face in (("stick_slip", color), ("cycle", "none")):
                for ext, marker in ((False, "o"), (True, "s")):
                    cyc = (rows["regime"] == regime).to_numpy() & (extra == ext)
                    if cyc.any():
                        kind = "stick-slip" if regime == "stick_slip" else "cycle without stick"
                        tag = " (extrapolated)" if ext else ""
                        mfc = "none" if ext else face
                        ax.plot(x[cyc], rows["omega_max"][cyc], marker, mfc=mfc, mec=color,
                                ms=5, label=f"{kind}{tag}: max, min, {name}")
                        ax.plot(x[cyc], rows["omega_min"][cyc], marker, mfc=mfc, mec=color, ms=5)
            lost = ~rows["settled"].to_numpy(bool)
            if lost.any():
                ax.plot(x[lost], np.full(lost.sum(), -0.06 * top), marker="$?$", ls="none",
                        color=color, ms=7, label=f"not settled, {name}")
        ax.set_xlabel(label("constant input voltage $u_c$", "V"))
        ax.set_ylabel(label(r"lower-disc velocity $\omega_l$", "rad/s"))
        ax.set_ylim(-0.12 * top, 1.08 * top)
        fig.legend(handles=ax.get_legend_handles_labels()[0], loc="outside lower center",
                   fontsize=7, ncols=3)
        ax.set_title(title or "Measured bifurcation diagram (cf. Fig. 12a)", loc="left")
    return fig


def plot_periods(table: pd.DataFrame, summary: Mapping[str, Any] | None = None,
                 title: str = "") -> Figure:
    """The period of the measured limit cycles against ``u_c`` (cf. Fig. 12b), one colour per
    start, error bars = the standard deviation over the steady cycles."""
    with style():
        fig, ax, grid, shift = _against_voltage(table, summary, 3.2)
        shown = False
        for start in STARTS:
            rows = table[(table["start"] == start) & table["regime"].isin(VIBRATING)]
            if rows.empty:
                continue
            shown = True
            for regime, face in (("stick_slip", START_COLORS[start]), ("cycle", "none")):
                sel = rows[rows["regime"] == regime]
                if sel.empty:
                    continue
                ax.errorbar(sel["u_c"] + shift[start], sel["period"], yerr=sel["period_std"],
                            fmt="o", mfc=face, mec=START_COLORS[start], ecolor=START_COLORS[start],
                            ms=5, capsize=2,
                            label=f"{regime.replace('_', '-')}, {START_LABELS[start]}")
        if not shown:
            ax.text(0.5, 0.5, "no limit cycle observed", ha="center", va="center",
                    transform=ax.transAxes, color=COLORS["measured"])
        pad = max(0.05 * (grid[-1] - grid[0]), _step(grid))
        ax.set_xlim(grid[0] - pad, grid[-1] + pad)
        ax.set_xlabel(label("constant input voltage $u_c$", "V"))
        ax.set_ylabel(label("period $T$", "s"))
        if shown:
            ax.set_ylim(bottom=0.0)
            ax.legend(loc="upper right", fontsize=7)
        ax.set_title(title or "Period of the measured limit cycles (cf. Fig. 12b)", loc="left")
    return fig




def plot_timeseries(table: pd.DataFrame, traces: pd.DataFrame, title: str = "") -> Figure:
    """Time series of the estimated ``omega_l`` after the last change of ``u`` (cf. Fig. 13): one
    row per voltage of ``traces`` (``experiment_timeseries.csv``), one column per start; the
    transient in grey, the steady part in the lower-disc colour, with the measured extremes
    (dashed) or the mean (dotted) of the run's row of ``table`` (``experiment.csv``)."""
    voltages = list(dict.fromkeys(traces["u_c"])) or [0.0]
    rows = table.set_index("run") if not table.empty else table
    with style():
        fig, axes = new_figure(len(voltages), 2, sharex=True)
        fig.set_size_inches(7.2, 1.7 * len(voltages) + 0.6)
        for i, u in enumerate(voltages):
            for j, start in enumerate(STARTS):
                ax = axes[i, j]
                trace = traces[(traces["u_c"] == u) & (traces["start"] == start)]
                run = trace["run"].iloc[0] if not trace.empty else ""
                if not run or run not in rows.index:
                    ax.text(0.5, 0.5, "no run", ha="center", va="center",
                            transform=ax.transAxes, color=COLORS["measured"])
                    ax.set_title(f"$u_c$ = {u:g} V, {START_LABELS[start]}", loc="left",
                                 fontsize=8)
                    continue
                st = rows.loc[run]
                t, omega = trace["t"].to_numpy(float), trace["omega_l"].to_numpy(float)
                rel = t - st["step_time"]
                steady = t >= st["settled_from"] if st["settled"] else np.zeros(t.size, bool)
                ax.plot(rel, np.where(steady, np.nan, omega), color=COLORS["measured"],
                        lw=0.8, label="transient")
                ax.plot(rel, np.where(steady, omega, np.nan), color=COLORS["lower"],
                        lw=0.8, label="steady part")
                if st["regime"] in VIBRATING:
                    for value in (st["omega_max"], st["omega_min"]):
                        ax.axhline(value, color=COLORS["static"], lw=0.7, ls="--")
                elif st["settled"]:
                    ax.axhline(st["omega_mean"], color=COLORS["static"], lw=0.7, ls=":")
                what = st["regime"].replace("_", "-") if st["settled"] else "not settled"
                what += " (extrapolated)" if st["extrapolated"] else ""
                ax.set_title(f"$u_c$ = {u:g} V, {START_LABELS[start]}: {what}", loc="left",
                             fontsize=8)
                if j == 0:
                    ax.set_ylabel(label(r"$\omega_l$", "rad/s"))
        for ax in axes[-1]:
            ax.set_xlabel(label("time since the last change of $u$", "s"))
        handles = [h for h in axes[0, 0].get_lines()[:2]]
        if handles:
            fig.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=7)
        fig.suptitle(title or "Measured lower-disc velocity (cf. Fig. 13)", fontsize=10)
    return fig


def _volts(x: Any) -> str:
    return "—" if x is None else f"{float(x):g} V"


def _evidence_text(result: Mapping[str, Any]) -> str:
    """" (k of n runs behind it extrapolated)" when some are."""
    k = result.get("extrapolated_runs") or 0
    return f" ({k} of {result.get('runs')} runs behind it extrapolated)" if k else ""


def _boundary_text(nov: Mapping[str, Any]) -> str:
    if nov.get("value") is None:
        return nov.get("absent_reason", "not determined")
    return (f"u_c ≥ {nov['value']:g} V (the boundary lies in ({nov['lower_bound']:g}, "
            f"{nov['upper_bound']:g}] V, resolution {nov['resolution']:g} V)"
            + _evidence_text(nov))


def _coexistence_text(coex: Mapping[str, Any]) -> str:
    if coex.get("value") is None:
        res = coex.get("resolution")
        return "none observed" + ("" if res is None else f" (grid spacing up to {res:g} V)")
    lo, hi = coex["value"]
    low_edge, high_edge = coex["lower_edge"], coex["upper_edge"]
    text = f"[{lo:g}, {hi:g}] V observed; lower edge in ({_volts(low_edge[0])}, {lo:g} V], " \
           f"upper edge in [{hi:g} V, {_volts(high_edge[1])})"
    if coex.get("resolution") is not None:
        text += f", resolution {coex['resolution']:g} V"
    text += _evidence_text(coex)
    return text + (f"; {coex['note']}" if coex.get("note") else "")


_SHOWN = {
    "run": "run", "u_c": "u_c [V]", "start": "start", "regime": "regime",
    "omega_mean": "ω mean [rad/s]", "omega_max": "ω max [rad/s]", "omega_min": "ω min [rad/s]",
    "period": "T [s]", "period_std": "T std [s]", "stick_fraction": "stick fraction",
    "n_cycles": "cycles", "settled": "settled", "extrapolated": "extrapolated",
    "decay_rate": "decay rate [1/s]", "decay_rate_se": "± [1/s]", "transient": "transient [s]",
    "settle_reason": "how settled / why not",
}


def experiment_section(experiments: Mapping[str, Mapping[str, Any]]) -> Section:
    """The "Experimental bifurcation diagrams" section of the report.

    ``experiments`` maps condition ids to ``{"table": DataFrame (experiment.csv, read by
    :func:`stickslip.experiment.read_table`), "summary": dict (experiment_summary.json),
    "figures": {"diagram", "period", "timeseries": PNG path or Figure}}``.
    """
    intro = paragraph(
        "The procedure of Section 5.1 of Mihajlovic et al. (2006) applied to every steady-state "
        "run: after the last change of the input voltage, the end of the transient is found from "
        "the signal (agreeing cycles, or a velocity constant within the resolution, held long "
        "enough); the steady state is classified as stuck, equilibrium, stick-slip or cycle "
        "(a limit cycle without stick), and measured: the mean velocity of equilibria (x), the "
        "mean local maxima and minima of cycles (o), their period and stick fraction. Velocities "
        "are estimated from the encoder angles over a window W; the velocity resolution is the "
        "largest error the encoder's quantisation can cause in that estimate, and every "
        "threshold is a multiple of it. An oscillation that still decays at the end of its record "
        "is fitted by the envelope of its extrema; when its decay rate is measurable its limit "
        "(an equilibrium, or a cycle whose amplitude converges) is reported as extrapolated, with "
        "the rate. Runs that reach no steady state within their record and whose limit cannot be "
        "extrapolated are reported as not settled, with the reason, instead of being forced into "
        "a regime.")
    if not experiments:
        return Section(title="Experimental bifurcation diagrams", anchor="experiment",
                       blocks=(intro, paragraph("No valid condition to analyse.")))
    overview = pd.DataFrame([{
        "condition": name,
        "runs": e["summary"]["runs"],
        "settled": e["summary"]["settled_runs"],
        "no vibration above": _boundary_text(e["summary"]["no_vibration_above"]),
        "co-existence": _coexistence_text(e["summary"]["coexistence"]),
    } for name, e in experiments.items()])
    blocks = [intro, html_table(overview, caption="Per condition: the voltage above which no "
                                "vibration is seen (cf. 3.8 V in Section 5.1) and the interval "
                                "where the two starts settle differently")]
    subsections = []
    for name, e in experiments.items():
        table, summary, figures = e["table"], e["summary"], e["figures"]
        res = table["omega_resolution"].median() if not table.empty else math.nan
        q = table["angle_step"].median() if not table.empty else math.nan
        extrapolated = summary.get("extrapolated_runs") or 0
        sub = [paragraph(
            f"No vibration above: {_boundary_text(summary['no_vibration_above'])}. "
            f"Co-existence: {_coexistence_text(summary['coexistence'])}. "
            f"{summary['settled_runs']} of {summary['runs']} runs settled"
            + (f", {extrapolated} of them extrapolated from an oscillation that still decayed at "
               "the end of the record" if extrapolated else "")
            + f". Resolution: encoder step {q:.4g} rad, velocity {res:.3g} rad/s.")]
        sub.append(figure_html(figures["diagram"], caption="Measured bifurcation diagram (cf. "
                               "Fig. 12a): x = mean ω_l of an equilibrium (stuck at 0), o = mean "
                               "maxima and minima of a limit cycle (filled: stick-slip); hollow "
                               "diamonds and squares: the limit of an oscillation that still "
                               "decayed at the end of the record (extrapolated equilibrium, "
                               "cycle); colours tell the starts apart, ? marks runs that did not "
                               "settle.",
                               alt=f"bifurcation diagram, {name}"))
        sub.append(figure_html(figures["period"], caption="Period of the measured limit cycles "
                               "against u_c (cf. Fig. 12b); bars: standard deviation over the "
                               "steady cycles.", alt=f"periods, {name}"))
        sub.append(figure_html(figures["timeseries"], caption="Estimated ω_l after the last "
                               "change of u for a few voltages, from rest (left) and spun up "
                               "(right) (cf. Fig. 13); grey: transient, red: steady part, dashed: "
                               "measured extremes, dotted: measured mean.",
                               alt=f"time series, {name}"))
        shown = table[[c for c in _SHOWN if c in table.columns]].rename(columns=_SHOWN)
        sub.append(details(f"Runs ({len(table)})", html_table(shown, float_format="{:.4g}",
                                                             nowrap=("run", "regime"))))
        if summary["unsettled"]:
            lost = pd.DataFrame(summary["unsettled"])[["run", "u_c", "start", "reason"]]
            sub.append(details(f"Runs that did not settle ({len(lost)})", html_table(lost)))
        subsections.append(Section(title=f"Condition: {name}", blocks=tuple(sub),
                                   anchor=f"experiment-{slug(name)}"))
    return Section(title="Experimental bifurcation diagrams", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="experiment")
