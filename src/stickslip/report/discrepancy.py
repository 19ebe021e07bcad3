"""The report's "What the model gets wrong" section and the discrepancy figures, drawn from the
result files of ``diagnose_discrepancy`` (``discrepancy.json``, ``discrepancy_evidence.csv``,
``discrepancy_timeseries.csv``, ``extended/continuation.csv``; :mod:`stickslip.discrepancy`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..model import StribeckViscous
from ..results import KIND_PERIODIC
from .diagrams import plot_experiment_overlay
from .html import Section, details, figure_html, html_table, paragraph
from .style import COLORS, new_figure, style
from .style import label as axis_label

#: The sources of ``discrepancy_timeseries.csv`` and how each is drawn (colour, line width).
TIMESERIES_STYLE: dict[str, tuple[str, float]] = {
    "measured": ("measured", 2.5), "identified model": ("model", 0.8),
    "extended model": ("lower", 0.8)}


def plot_evidence(document: Mapping[str, Any], evidence: pd.DataFrame):
    """The evidence for the verdict, from the nominal model's residuals
    (``discrepancy_evidence.csv``): (a) the structure the named (or, with no name, the
    strongest) candidate explains in slip, (b) the break-away torque against the preceding
    stick time, measured and as the candidate predicts it; with rows of block ``location``
    (structure the candidates leave), (c) and (d) where it lives (:func:`plot_location`)."""
    v = {n: float(e["value"]) for n, e in document["nominal_refit"].items()}
    names = evidence["evidence_for"].dropna()
    name = str(names.iloc[0]) if len(names) else ""
    lo = evidence[evidence.block == "lower"]
    up = evidence[evidence.block == "upper"]
    bk = evidence[evidence.block == "breakaway"]
    where = evidence[evidence.block == "location"]
    omega, r = lo.omega_l.to_numpy(float), lo.residual.to_numpy(float)
    dot = {"linestyle": "none", "marker": ".", "ms": 2}
    with style():
        fig, axes = new_figure(2 if len(where) else 1, 2)
        ax0, ax1 = axes[0]
        if len(where):
            plot_location(document.get("location") or {}, where, axes[1, 0], axes[1, 1])
        ylabel = axis_label("residual torque of the nominal model", "N m")
        if name == "frictional_memory":
            measured = lo.friction_torque.to_numpy(float)
            acc = lo.omega_l_dot.to_numpy(float)
            for sel, lab, col in ((acc > 0, "accelerating", COLORS["lower"]),
                                  (acc <= 0, "decelerating", COLORS["upper"])):
                ax0.plot(omega[sel], measured[sel], color=col, label=lab, **dot)
            top = float(np.max(np.abs(omega))) if omega.size else 0.0
            grid = np.linspace(1e-3, max(top, 0.5), 300)
            law = StribeckViscous(v["T_sl"], v["T_cl"], v["omega_sl"], v["delta_sl"], v["b_l"])
            ax0.plot(grid, law.T_c(grid), color=COLORS["model"], label="nominal fit")
            ax0.plot(-grid, -law.T_c(grid), color=COLORS["model"])
            x_label, ylabel = r"lower-disc velocity $\omega_l$", axis_label(
                "friction torque $T_{fl}$", "N m")
            form = document.get("candidates", {}).get(name, {}).get("form", "")
            x_unit, title = "rad/s", "(a) friction-velocity loops" + (
                " (memory over the slip angle)" if form == "slip" else "")
        elif name == "position_friction":
            ax0.plot(lo.theta_l, r, color=COLORS["lower"], **dot)
            lined_up = document.get("candidates", {}).get(name, {}).get("per_run", False)
            x_label, x_unit = (r"lower-disc angle $\theta_l$"
                               + (", each run's fitted phase lined up," if lined_up else "")
                               + r" mod $2\pi$"), "rad"
            title = "(a) slip residual against angle"
        elif name == "thermal_drift":
            ax0.plot(lo.t / 60.0, r, color=COLORS["lower"], **dot)
            x_label, x_unit, title = "time, runs in recorded order", "min", \
                "(a) slip residual against time"
        elif name == "string_damping":
            ax0.plot(lo.alpha_dot, r, color=COLORS["lower"], label="lower equation", **dot)
            ax0.plot(up.alpha_dot, up.residual, color=COLORS["upper"], label="upper equation",
                     **dot)
            x_label, x_unit = r"string twist rate $\dot\alpha$", "rad/s"
            title = "(a) residuals against twist rate"
        else:
            ax0.plot(omega, r, color=COLORS["lower"], **dot)
            x_label, x_unit = r"lower-disc velocity $\omega_l$", "rad/s"
            title = "(a) slip residual against velocity"
        ax0.set_xlabel(axis_label(x_label, x_unit))
        ax0.set_ylabel(ylabel)
        ax0.set_title(title, loc="left")
        if ax0.get_legend_handles_labels()[0]:
            ax0.legend(loc="best", markerscale=4)
        if len(bk):
            t_s = np.maximum(bk.stick_time.to_numpy(float), 1e-3)
            ax1.plot(t_s, bk.breakaway_torque, "o", ms=3, fillstyle="none",
                     color=COLORS["measured"], label="measured")
            ax1.plot(t_s, bk.nominal, "+", ms=4, color=COLORS["model"], label="nominal model",
                     linestyle="none")
            ax1.plot(t_s, bk.candidate, ".", ms=3, color=COLORS["lower"],
                     label=f"with {name}", linestyle="none")
            ax1.set_xscale("log")
            ax1.legend(loc="best")
        ax1.set_xlabel(axis_label("preceding stick time $t_s$", "s"))
        ax1.set_ylabel(axis_label("break-away torque", "N m"))
        ax1.set_title("(b) break-away torque", loc="left")
        fig.suptitle(f"{document['condition']}: evidence for {name}"
                     + ("; where the unexplained lives" if len(where) else ""))
    return fig


def plot_location(location: Mapping[str, Any], rows: pd.DataFrame, ax_where, ax_signal) -> None:
    """Where the structure the candidates leave lives, from the ``location`` rows of
    ``discrepancy_evidence.csv``: (c) per block, then per phase of the located block (or of the
    block of the largest share when none is located), the share of the equations and of what
    the generic terms remove, with the phase's residual RMS over the block's; (d) the partial
    R^2 of each measured signal per block."""
    eq = rows[rows.aspect == "equation"]
    block = location.get("equation")
    if not block and len(eq):
        block = str(eq.of_block.iloc[int(np.nanargmax(eq.improvement_share.to_numpy(float)))]
                    ) if eq.improvement_share.notna().any() else str(eq.of_block.iloc[0])
    ph = rows[(rows.aspect == "phase") & (rows.of_block == block)]
    labels = [str(b) for b in eq.of_block] + [str(p).replace("_", " ") for p in ph.phase]
    share_rows = np.concatenate([eq.row_share.to_numpy(float), ph.row_share.to_numpy(float)])
    share_gain = np.concatenate([eq.improvement_share.to_numpy(float),
                                 ph.improvement_share.to_numpy(float)])
    x = np.arange(len(labels), dtype=float)
    x[len(eq):] += 0.8  # a gap between the blocks and the phases
    ax_where.bar(x - 0.2, share_rows, 0.4, color=COLORS["measured"], label="share of equations")
    ax_where.bar(x + 0.2, share_gain, 0.4, color=COLORS["accent"],
                 label="share of what the generic terms remove")
    top = np.nan_to_num(np.maximum(share_rows, share_gain))[len(eq):]
    for xi, yi, ratio in zip(x[len(eq):], top, ph.rms_ratio.to_numpy(float), strict=True):
        if np.isfinite(ratio):  # the phase's residual RMS over the block's
            ax_where.annotate(f"{ratio:.1f}x", (xi, max(yi, 0.0)), xytext=(0, 2),
                              textcoords="offset points", ha="center", fontsize=6)
    if len(eq):
        ax_where.axvline(x[len(eq) - 1] + 0.9, ymax=0.78, color=COLORS["static"], lw=0.6)
    ax_where.set_xticks(x, labels, rotation=35, ha="right", fontsize=7)
    ax_where.set_ylabel(axis_label("share", "-"))
    ax_where.set_title(f"(c) equations | phases of {block}", loc="left", fontsize=9)
    low = float(np.nanmin(np.append(share_gain, 0.0)))
    ax_where.set_ylim(min(low * 1.1, 0.0), 1.35)  # room for the legend above the bars
    ax_where.legend(loc="upper center", fontsize=6, ncol=2)
    sig = rows[rows.aspect == "signal"]
    names = list(dict.fromkeys(sig.signal))
    colors = {"upper": COLORS["upper"], "lower": COLORS["lower"],
              "breakaway": COLORS["measured"]}
    blocks = list(dict.fromkeys(sig.of_block))
    width = 0.8 / max(len(blocks), 1)
    for k, b in enumerate(blocks):
        of = sig[sig.of_block == b].set_index("signal").reindex(names)
        ax_signal.bar(np.arange(len(names)) + (k - (len(blocks) - 1) / 2) * width,
                      of.partial_r2.to_numpy(float), width, color=colors.get(b, COLORS["model"]),
                      label=f"{b} equations")
    ax_signal.set_xticks(np.arange(len(names)), [n.replace("_", " ") for n in names],
                         rotation=35, ha="right", fontsize=7)
    ax_signal.set_ylim(0, 1)
    ax_signal.set_ylabel(axis_label("partial $R^2$ of the residual", "-"))
    ax_signal.set_title("(d) which signal it follows", loc="left", fontsize=9)
    ax_signal.legend(loc="upper right", fontsize=6)


def plot_before_after(document: Mapping[str, Any], extended: pd.DataFrame,
                      identified_table: pd.DataFrame, identified_points: Mapping[str, Any],
                      experiment_table: pd.DataFrame):
    """The identified model's diagram (path following, lines; ``continuation.csv``) and the
    extended model's (``extended/continuation.csv``) over the experiment's: its followed
    branches as thin lines (dotted where unstable), or the dots of its sweeps."""
    fig = plot_experiment_overlay(identified_table, identified_points, experiment_table,
                                  title=f"{document['condition']}: diagram before "
                                  "(identified model) and after (extended model)")
    if len(extended):
        ax_d, ax_p = fig.axes[0], fig.axes[1]
        swept = extended.branch.str.startswith("sweep").all()
        color = COLORS["accent"]
        handles = []
        for _, rows in extended.groupby("branch", sort=False):
            periodic = (rows.kind == KIND_PERIODIC).all()
            for stable in (True, False):
                keep = rows.stable.astype(bool) == stable
                if not keep.any():
                    continue
                if swept:  # separate steady states: dots
                    rows_s = rows[keep]
                    style = {"linestyle": "none", "marker": ".", "ms": 3}
                else:  # a followed branch: the line broken where the stability changes
                    rows_s = rows.where(keep)
                    style = {"lw": 0.9, "linestyle": "-" if stable else ":"}
                y_hi = rows_s.omega_max if periodic else rows_s.omega_eq
                line = ax_d.plot(rows_s.u_c, y_hi, color=color, **style)
                if periodic:
                    ax_d.plot(rows_s.u_c, rows_s.omega_min, color=color, **style)
                    ax_p.plot(rows_s.u_c, rows_s.period, color=color, **style)
                if stable and not handles:
                    line[0].set_label("extended model" + (" (sweeps)" if swept else ""))
                    handles += line
        E = (document.get("extended_diagram") or {}).get("E") or {}
        if E.get("u_c") is not None and E.get("omega_l") is not None:
            handles += ax_d.plot([E["u_c"]], [E["omega_l"]], marker="o", mfc="none",
                                 color=color, linestyle="none", label="E, extended model")
        ax_d.legend(handles=handles, loc="upper left", fontsize="x-small")
    return fig


def plot_timeseries_comparison(document: Mapping[str, Any], timeseries: pd.DataFrame):
    """Measured lower-disc velocity of a few vibrating steady-state runs from rest, with the
    identified (before) and the extended (after) model's simulation of the same logged voltage
    (``discrepancy_timeseries.csv``: the last 20 s of each)."""
    runs = list(dict.fromkeys(timeseries.run))
    with style():
        fig, axes = new_figure(max(len(runs), 1), 1, sharex=False)
        fig.set_size_inches(7.2, 1.8 * max(len(runs), 1) + 0.6)
        for ax, run in zip(axes[:, 0], runs, strict=False):
            of_run = timeseries[timeseries.run == run]
            for source, (color, lw) in TIMESERIES_STYLE.items():
                part = of_run[of_run.source == source]
                if len(part):
                    ax.plot(part.t, part.omega_l, color=COLORS[color], lw=lw, label=source)
            ax.set_title(f"{run}: $u_c$ = {float(of_run.u_c.iloc[0]):g} V", loc="left",
                         fontsize=8)
            ax.set_ylabel(axis_label(r"$\omega_l$", "rad/s"))
        axes[-1, 0].set_xlabel(axis_label("time in the run", "s"))
        if runs:
            axes[0, 0].legend(loc="upper right", fontsize=7)
        fig.suptitle(f"{document['condition']}: time series, measured and simulated",
                     fontsize=10)
    return fig


def errors_table(doc: Mapping[str, Any]) -> pd.DataFrame:
    """Before/after (and held-out) errors as rows of a table."""
    cols = {}
    de = doc.get("diagram_errors", {})
    ho = doc.get("held_out_prediction") or {}
    for key, errs in (("identified model", de.get("before")), ("extended model", de.get("after")),
                      ("held out: nominal", ho.get("nominal")),
                      ("held out: extended", ho.get("extended"))):
        if not errs:
            continue
        cols[key] = {
            "E error [V]": (errs.get("E") or {}).get("error"),
            "no-vibration boundary error [V]": errs["no_vibration_above"]["error"],
            "co-existence voltages mismatched": errs["coexistence_voltages"]["mismatched"],
            "regime agreement [-]": errs["regime_agreement"],
            "RMS omega_max [rad/s]": errs["rms_omega_max"],
            "RMS omega_min [rad/s]": errs["rms_omega_min"],
            "RMS period [s]": errs["rms_period"],
        }
    return pd.DataFrame(cols)


def location_phases_table(location: Mapping[str, Any]) -> pd.DataFrame:
    """The phases of the located equation (``discrepancy.json``: ``location.phases``), empty
    when no equation was located."""
    block = location.get("equation")
    phases = (location.get("phases") or {}).get(block or "", {})
    return pd.DataFrame([{
        "phase": p.replace("_", " "), "equations": e["equations"],
        "share of equations [-]": e["row_share"],
        "share of what the generic terms remove [-]": e["improvement_share"],
        "residual RMS / block's [-]": e["rms_ratio"]} for p, e in phases.items()])


def tests_table(doc: Mapping[str, Any]) -> pd.DataFrame:
    return pd.DataFrame([{
        "candidate": t["candidate"], "against": t["against"],
        "held-out gain [-]": t["statistic"]["held_out_gain"],
        "Wilcoxon p": t["statistic"]["wilcoxon_p"],
        "signature": "yes" if t["signature"] else "no", "note": t["signature_note"],
        "significant": "yes" if t["significant"] else "no"} for t in doc["tests"]])


def shared_table(shared: Mapping[str, Any]) -> pd.DataFrame:
    """The shared parameters across conditions (``shared_parameters.json``), one row each."""
    return pd.DataFrame([{
        "cause": cause, "parameter": name, "unit": e["unit"],
        "conditions": ", ".join(e["conditions"]),
        "values": ", ".join(f"{x:.6g} +- {s:.2g}" for x, s in
                            zip(e["values"], e["standard_errors"], strict=True)),
        "p (same in all)": e.get("p_value"),
        "pooled": (f"{e['pooled']:.6g} +- {e['pooled_standard_error']:.2g}"
                   if e.get("pooled") is not None else "-"),
        "verdict": e.get("sentence") or e.get("reason")}
        for cause, entries in shared.get("causes", {}).items() for name, e in entries.items()])


def report_section(documents: Mapping[str, tuple[Mapping[str, Any], Mapping[str, str]]],
                   shared: Mapping[str, Any] | None = None):
    """The report's "What the model gets wrong" section: per condition the verdict in a
    sentence, the evidence of the winning candidate, the diagram before and after, the tests
    and the errors; ``shared``: the shared parameters across conditions
    (``results/comparison/shared_parameters.json``)."""
    blocks = [paragraph(
        "Where the identified model disagrees with the measurements, and why. Each candidate "
        "cause (friction varying with the lower disc's angle, frictional memory, dwell-time "
        "stiction, thermal drift of the oil, string damping) extends the model by the terms "
        "its physics predicts; each extension is scored by how much better it predicts runs "
        "it was not fitted on (cross-validation across runs, Wilcoxon test over the runs, "
        "level alpha per test). Forward selection names a cause only when its held-out gain is "
        "significant and its signature holds; generic terms then test for structure that "
        "remains. The extended model is simulated on the logged voltages and analysed like "
        "the experiment (before: the identified model).")]
    rows = [{"condition": c, "verdict": ", ".join(doc["verdict"]), "summary": doc["summary"]}
            for c, (doc, _) in documents.items()]
    if rows:
        blocks.append(html_table(pd.DataFrame(rows), caption="Verdict per condition"))
    pooled = shared_table(shared or {})
    if not pooled.empty:
        blocks.append(html_table(pooled, caption="Parameters that should be the same in every "
                                 "condition of the rig, where their cause is named: are they "
                                 f"(homogeneity test, level {shared['alpha']:g}), and their "
                                 "pooled value where they are"))
    subsections = []
    for c, (doc, figs) in documents.items():
        sub = [paragraph(doc["summary"])]
        where = doc.get("location") or {}
        if where.get("blocks"):  # the generic terms found structure: where it lives
            sub.append(paragraph(where["sentence"]))
        caption = ("Evidence: the nominal model's residual structure that the named (or "
                   "strongest) candidate explains, and the break-away torque against the "
                   "preceding stick time")
        if where.get("blocks"):
            caption += ("; where the structure the candidates leave lives: per equation and "
                        "phase of the cycle, the share of the equations and of what generic "
                        "terms remove (above the bars: the phase's residual RMS over the "
                        "block's), and the partial R^2 of measured signals")
        sub += [figure_html(figs["evidence"], caption=caption + ".", alt=f"evidence, {c}"),
                figure_html(figs["diagram"], caption="Bifurcation diagram before (identified "
                            "model, path following) and after (extended model, orange: path "
                            "following with its friction states, dotted where unstable, E "
                            "circled; dots of simulated sweeps for position-dependent "
                            "friction) over the experiment (circles, crosses).",
                            alt=f"diagram before and after, {c}"),
                figure_html(figs["timeseries"], caption="Time series: measured lower-disc "
                            "velocity and the models' simulations of the same logged voltage.",
                            alt=f"time series, {c}")]
        phases = location_phases_table(where)
        if not phases.empty:
            sub.append(details(f"Where the unexplained lives: the phases of the "
                               f"{where.get('equation')} equations",
                               html_table(phases, caption="In-sample residuals of the base "
                                          "model (the nominal model with the named causes) "
                                          "and of the generic terms")))
        errors = errors_table(doc)
        if not errors.empty:
            sub.append(html_table(errors, index=True, caption="Errors against the experiment "
                                  "(simulated steady-state runs through the experiment's "
                                  "analysis); held out: fitted on the identification runs only"))
        sub.append(details("Tests of the forward selection", html_table(tests_table(doc))))
        if doc.get("held"):
            held = pd.DataFrame([{"parameter": n, **e} for n, e in doc["held"].items()])
            sub.append(html_table(held, caption="Held in every fit (not determined by these "
                                  "data): value, source and reason"))
        skipped = [f"{k}: {v['reason']}" for k, v in (doc.get("simulations") or {}).items()
                   if not v.get("simulated") and v.get("reason")
                   and v["reason"] != "simulate is off"]
        if skipped:
            sub.append(paragraph("Not simulated: " + "; ".join(skipped) + "."))
        if doc.get("extension"):
            ext = pd.DataFrame([{"cause": n, "parameter": k, "value": v,
                                 "standard error": p.get(k + "_se"),
                                 "unit": doc["extension_units"][n].get(k, "")}
                                for n, p in doc["extension"].items() for k, v in p.items()
                                if not k.endswith("_se")])
            sub.append(html_table(ext, caption="Fitted extension"))
        subsections.append(Section(title=c, blocks=tuple(sub), anchor=f"discrepancy-{c}"))
    return Section(title="What the model gets wrong", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="discrepancy")
