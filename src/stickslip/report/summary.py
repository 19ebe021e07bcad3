"""The report's summary, cross-condition comparison and provenance sections.

- :func:`summary_section` -- the table at the top of the report: one row per valid condition
  (normal force, temperature band, the lower-disc friction parameters of eq. (4) with 95 %
  intervals, ``u_E``, the Hopf voltages, the fold E of the model and of the experiment, the
  verdict of the discrepancy stage), read from ``results/summary.csv``
  (:mod:`stickslip.report.tracking`), and what changed since the last run on different data;
- :func:`comparison_section` -- the identified friction and the bifurcation diagrams of all
  conditions together, with the measured friction and the experimental diagrams (Figs. 14-17
  of the paper), and the series in normal force and in temperature that the paper discusses;
- :func:`provenance_section` -- input checksums, configuration, software, git commit, time per
  stage.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from markupsafe import escape
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..continuation import load_diagram
from ..model import UNITS, Parameters
from ..results import EQUILIBRIUM_REGIMES, VIBRATING
from .diagrams import OVERLAY_COLORS, plot_overlay
from .html import (
    NA,
    Section,
    details,
    figure_html,
    flatten_config,
    html_table,
    paragraph,
    run_dependent,
    short_commit,
    slug,
)
from .style import style
from .tracking import VERDICT_SEPARATOR, summary_number

#: The parameters the summary table shows: the lower-disc friction of eq. (4), identified per
#: condition (Figs. 14, 17a).
KEY_PARAMETERS: tuple[str, ...] = ("T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")


def _g(x: float | None, digits: int = 4) -> str | None:
    return None if x is None else f"{x:.{digits}g}"


def band_text(low: Any, high: Any) -> str | None:
    """A temperature band ``"25–30"`` (one number if ``low == high``)."""
    lo, hi = summary_number(low), summary_number(high)
    if lo is None or hi is None:
        return None
    return f"{lo:g}" if lo == hi else f"{lo:g}–{hi:g}"


def with_interval(row: Mapping[str, str], key: str) -> str | None:
    """Parameter ``key`` of a summary row with its 95 % interval: ``"0.3059 ± 0.030"`` when
    the interval is symmetric (value ± 1.96 standard errors), else ``"0.31 [0.27, 0.34]"``;
    None if absent. The line may break before the interval only."""
    value = summary_number(row.get(key, ""))
    if value is None:
        return None
    low = summary_number(row.get(f"{key}_ci95_low", ""))
    high = summary_number(row.get(f"{key}_ci95_high", ""))
    if low is None or high is None:
        return _g(value)
    half = (high - low) / 2
    if math.isclose(high - value, value - low, rel_tol=1e-3, abs_tol=1e-12 * abs(value)):
        return f"{_g(value)} ±\u00a0{half:.2g}"
    return f"{_g(value)} [{_g(low)},\u00a0{_g(high)}]"


def bracket_text(row: Mapping[str, str]) -> str | None:
    """The experimental E as its bracket ``"(low, high]"``, or its value alone."""
    low = summary_number(row.get("E_experiment_low_V"))
    high = summary_number(row.get("E_experiment_high_V"))
    if low is not None and high is not None:
        return f"({_g(low)}, {_g(high)}]"
    return _g(summary_number(row.get("E_experiment_V")))


def verdict_labels(cell: str) -> str | None:
    """The ``verdict`` cell for reading: ``"frictional memory, hysteresis"``; None if empty."""
    if not cell:
        return None
    return ", ".join(label.replace("_", " ") for label in cell.split(VERDICT_SEPARATOR))


def bullet_list(items: Sequence[str]) -> str:
    """A list of plain-text items (escaped)."""
    body = "\n".join(f"<li>{escape(item)}</li>" for item in items)
    return f"<ul>\n{body}\n</ul>"


def conditions_table(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary rows for reading: units in the headers, parameters with their intervals."""
    rows = []
    for row in summary.to_dict(orient="records"):
        shown = {"condition": row["condition"],
                 "normal force [N]": _g(summary_number(row["normal_force_N"])),
                 "temperature [°C]": band_text(row["temperature_low_C"],
                                               row["temperature_high_C"])}
        for key in KEY_PARAMETERS:
            if key in summary.columns:
                shown[f"{key} [{UNITS.get(key, '-')}]"] = with_interval(row, key)
        shown.update({"u_E [V]": _g(summary_number(row["u_E_V"])),
                      "u_h1 [V]": _g(summary_number(row["u_h1_V"])),
                      "u_h2 [V]": _g(summary_number(row["u_h2_V"])),
                      "E model [V]": _g(summary_number(row["E_model_V"])),
                      "E experiment [V]": bracket_text(row),
                      "verdict": verdict_labels(row["verdict"])})
        if row.get("failures"):
            shown["verdict"] = (shown["verdict"] or "") + f" [{row['failures']}]"
        rows.append(shown)
    return pd.DataFrame(rows)


def changes_table(changes: pd.DataFrame) -> pd.DataFrame:
    """The rows of :func:`stickslip.report.tracking.changes_since_other_data` for reading."""
    return pd.DataFrame({
        "condition": changes["condition"],
        "quantity": changes["column"],
        "previous": changes["previous"].replace("", None),
        "current": changes["current"].replace("", None),
        "change": changes["change"],
        "compared with": [f"entry {e} ({t}), data {c[:12]}" for e, t, c in zip(
            changes["entry"], changes["recorded_at"], changes["previous_checksum"],
            strict=True)],
    })


def summary_section(summary: pd.DataFrame, discrepancies: Mapping[str, Mapping[str, Any]],
                    changes: pd.DataFrame, *, history_entries: int = 0,
                    history_file: str = "results/summary_history.csv",
                    summary_file: str = "results/summary.csv",
                    history_problem: str | None = None) -> Section:
    """The "Summary" section: the conditions' key results and what changed since the last
    run on different data.

    ``summary`` is ``results/summary.csv`` (:func:`stickslip.report.tracking.read_summary`);
    ``discrepancies`` maps conditions to their ``discrepancy.json`` (empty when the stage is
    not computed; its ``summary`` sentences are listed under the table); ``changes`` is
    :func:`stickslip.report.tracking.changes_since_other_data`; ``history_entries`` the number of
    entries in the history; ``history_problem`` why the history could not be read
    (:func:`stickslip.report.tracking.read_history_for_report`), shown instead of the comparison.
    """
    problem = None if history_problem is None else paragraph(
        f"The history {history_file} cannot be read, so this run appended nothing to it, left "
        f"it as it is and compares with no earlier run: {history_problem}")
    if summary.empty:
        return Section(title="Summary", anchor="summary", blocks=(paragraph(
            "No valid condition: nothing to summarise (see Measured data)."),
            *(() if problem is None else (problem,))))
    computed = bool(discrepancies)
    links = {"condition": {name: f"data-{slug(name)}" for name in summary["condition"]}}
    blocks = [
        paragraph(
            "One row per valid condition. Parameters of the lower-disc friction (eq. 4) with "
            "their 95 % intervals (± its half-width, or [low, high]); u_E the end of the "
            "equilibrium set (eq. 7); u_h1 "
            "and u_h2 the Hopf points of criterion (10)-(11) (B and C of Fig. 9); E the "
            "discontinuous fold bifurcation above which no stick-slip exists, from the "
            "identified model and from the experiment (the bracket of the voltage above which "
            "no steady-state run vibrates, Section 5.1)."),
        html_table(conditions_table(summary), caption="Conditions", css_class="data summary",
                   links=links, nowrap=("condition",)),
        paragraph(f"{NA}: the quantity does not exist for the condition (its section says "
                  "why)" + ("." if computed else "; verdict: the discrepancy stage is not "
                  "computed yet.")),
    ]
    sentences = [f"{name}: {discrepancies[name]['summary']}" for name in summary["condition"]
                 if (discrepancies.get(name) or {}).get("summary")]
    if sentences:
        blocks.append(bullet_list(sentences))
    if problem is not None:
        blocks += [paragraph(f"Every row is also in {summary_file} (keyed by the checksum of "
                             "the condition's raw data)."), problem]
    else:
        blocks.append(paragraph(
            f"Every row is also in {summary_file} (keyed by the checksum of the condition's "
            f"raw data) and, whenever it changes, appended to {history_file} "
            f"({history_entries} entr{'y' if history_entries == 1 else 'ies'} so far)."))
    change_blocks: tuple[str, ...]
    if problem is not None:
        change_blocks = (problem,)
    elif changes.empty:
        change_blocks = (paragraph(
            f"No earlier run on different data of these conditions is recorded in "
            f"{history_file}: nothing to compare with."),)
    else:
        change_blocks = (
            paragraph("Per condition, the values that differ from the condition's latest "
                      "recorded run on different raw data (another data checksum), with "
                      "current - previous; columns as in " + summary_file + "."),
            html_table(changes_table(changes), caption="Changed values",
                       nowrap=("quantity", "previous", "current", "change"),
                       float_format="{:.4g}"))
    return Section(title="Summary", blocks=tuple(blocks), anchor="summary", subsections=(
        Section(title="What changed since the last run on different data",
                blocks=change_blocks, anchor="summary-changes"),))


# -- comparison --------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ComparedCondition:
    """The results of one condition that the comparison draws.

    ``params``: the identified model; ``table``, ``points``: its bifurcation diagram
    (:func:`stickslip.continuation.load_diagram`); ``experiment``: ``experiment.csv`` (None if
    there is none).
    """

    params: Parameters
    table: pd.DataFrame
    points: Mapping[str, Any]
    experiment: pd.DataFrame | None = None


def load_compared(params: Sequence[str | Path], points: Sequence[str | Path],
                  experiments: Sequence[str | Path], order: Sequence[str] | None = None
                  ) -> dict[str, ComparedCondition]:
    """The :class:`ComparedCondition` of the conditions whose files are given (paths
    ``results/conditions/<condition>/{params.json, points.json, experiment.csv}``), in
    ``order`` (the conditions' names, e.g. those of the summary) or else in the order of
    ``params``."""
    models = {Path(p).parent.name: Parameters.from_dict(json.loads(Path(p).read_text()),
                                                        name=Path(p).parent.name)
              for p in params}
    diagrams = {Path(p).parent.name: load_diagram(Path(p).parent) for p in points}
    measured = {Path(p).parent.name: pd.read_csv(p) for p in experiments}
    if set(diagrams) != set(models):
        raise ValueError(f"the diagrams {sorted(diagrams)} and the models {sorted(models)} "
                         "are not of the same conditions")
    names = list(models) if order is None else list(order)
    if set(names) != set(models):
        raise ValueError(f"the order {names} does not name the conditions {sorted(models)}")
    return {name: ComparedCondition(models[name], *diagrams[name], measured.get(name))
            for name in names}


def plot_conditions(conditions: Mapping[str, ComparedCondition],
                    samples: pd.DataFrame | None = None, title: str = "") -> Figure:
    """The conditions together (Figs. 14-15, 17): the figure of
    :func:`stickslip.report.diagrams.plot_overlay` -- (a) identified lower-disc friction, (b)
    bifurcation diagrams, (c) periods -- with, in each condition's colour, the measured
    friction (``samples``: ``friction_samples.csv``, ``omega_l > 0``) in (a) and the
    experimental diagram in (b) and (c) (x: constant velocity, o: max and min of a
    vibration)."""
    if not conditions:
        with style():
            fig = Figure(figsize=(6.0, 2.0), layout="constrained")
            fig.text(0.5, 0.5, "no valid condition to compare", ha="center", va="center")
        return fig
    omega = samples["omega_l"] if samples is not None and len(samples) else pd.Series([15.0])
    omega_max = float(max(15.0, omega.quantile(0.995)))
    fig = plot_overlay({n: (c.table, c.points) for n, c in conditions.items()},
                       {n: c.params for n, c in conditions.items()}, title=title,
                       omega_max=omega_max)
    ax_f, ax_d, ax_p = fig.axes[:3]
    with style():
        for i, (name, c) in enumerate(conditions.items()):
            color = OVERLAY_COLORS[i % len(OVERLAY_COLORS)]  # plot_overlay's colour of the set
            if samples is not None and "condition" in samples:
                s = samples[(samples["condition"] == name) & (samples["omega_l"] > 0)]
                ax_f.plot(s["omega_l"], s["T_fl_measured"], linestyle="none", marker=".",
                          markersize=1.5, alpha=0.25, color=color, zorder=1)
            if c.experiment is not None and len(c.experiment):
                regime = c.experiment["regime"].fillna("").astype(str)
                eq = c.experiment[regime.isin(EQUILIBRIUM_REGIMES)]
                vib = c.experiment[regime.isin(VIBRATING)]
                kw = {"color": color, "linestyle": "none", "markersize": 4}
                ax_d.plot(eq["u_c"], eq["omega_mean"], marker="x", **kw)
                for column in ("omega_max", "omega_min"):
                    ax_d.plot(vib["u_c"], vib[column], marker="o", fillstyle="none", **kw)
                ax_p.plot(vib["u_c"], vib["period"], marker="o", fillstyle="none", **kw)
        ax_f.set_xlim(0.0, omega_max)
        # One legend below the panels: plot_overlay's (conditions, stable, unstable) and the
        # markers of the measurements.
        handles = list(fig.legends.pop().legend_handles) if fig.legends else []
        handles += [
            Line2D([], [], color="black", marker=".", linestyle="none",
                   label="measured friction"),
            Line2D([], [], color="black", marker="x", linestyle="none",
                   label="experiment: constant velocity"),
            Line2D([], [], color="black", marker="o", fillstyle="none", linestyle="none",
                   label="experiment: vibration (max, min)")]
        fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6))
    return fig


def trend(x: Sequence[float], y: Sequence[float | None]) -> str:
    """How ``y`` changes along increasing ``x``: ``increases``, ``decreases``, ``constant``,
    ``not monotonic``; pairs with ``y`` None are left out (and counted in the text)."""
    pairs = sorted((a, b) for a, b in zip(x, y, strict=True) if b is not None)
    if len(pairs) < 2:
        return "fewer than 2 values"
    steps = [b1 - b0 for (_, b0), (_, b1) in zip(pairs, pairs[1:], strict=False)]
    text = ("increases" if all(d > 0 for d in steps) else
            "decreases" if all(d < 0 for d in steps) else
            "constant" if all(d == 0 for d in steps) else "not monotonic")
    return text if len(pairs) == len(x) else f"{text} ({len(pairs)} of {len(x)} conditions)"


#: The trends along a series that Section 5.2 of the paper reports: (summary column, label,
#: along increasing normal force, along increasing temperature).
PAPER_TRENDS: tuple[tuple[str, str, str, str], ...] = (
    ("b_l", "b_l [N m s/rad]",
     "decreases (Fig. 14: higher viscous friction for lower normal force)",
     "decreases (lower temperature, more viscous oil; cf. Figs. 11 and 17)"),
    ("u_h2_V", "u_h2 [V]",
     "increases (Fig. 15: C', C'' at lower voltages for lower normal force)",
     "increases (Fig. 17b: C' at lower voltages at the lower temperature)"),
    ("E_model_V", "E model [V]",
     "increases (Fig. 15: E moves to lower voltages for lower normal force)",
     "increases (Fig. 17: smaller range of vibrations at the lower temperature)"),
    ("E_experiment_V", "E experiment [V]",
     "increases (Fig. 15, experimental)", "increases (Fig. 17, experimental)"),
)


@dataclass(frozen=True, slots=True)
class Series:
    """Conditions that differ in one quantity (``"normal force"`` or ``"temperature"``)."""

    varied: str
    fixed: str
    conditions: tuple[str, ...]
    values: tuple[float, ...]


def series_of(summary: pd.DataFrame) -> list[Series]:
    """The normal-force series (same temperature band, Figs. 14-15) and temperature series
    (same normal force, Fig. 17) of at least two conditions, in the order of ``summary``."""
    out = []
    rows = summary.to_dict(orient="records")
    bands: dict[tuple[str, str], list[dict]] = {}
    forces: dict[str, list[dict]] = {}
    for row in rows:
        bands.setdefault((row["temperature_low_C"], row["temperature_high_C"]), []).append(row)
        forces.setdefault(row["normal_force_N"], []).append(row)
    for (low, high), members in bands.items():
        if len(members) > 1:
            out.append(Series("normal force", f"{band_text(low, high)} °C",
                              tuple(m["condition"] for m in members),
                              tuple(float(m["normal_force_N"]) for m in members)))
    for force, members in forces.items():
        if len(members) > 1:
            mid = [(float(m["temperature_low_C"]) + float(m["temperature_high_C"])) / 2
                   for m in members]
            out.append(Series("temperature", f"{float(force):g} N",
                              tuple(m["condition"] for m in members), tuple(mid)))
    return out


def series_table(series: Series, summary: pd.DataFrame) -> pd.DataFrame:
    """Per quantity of :data:`PAPER_TRENDS`: its trend along the series and the paper's."""
    rows = summary.set_index("condition").loc[list(series.conditions)]
    paper = 2 if series.varied == "normal force" else 3
    out = []
    for entry in PAPER_TRENDS:
        column, label = entry[0], entry[1]
        values = [summary_number(v) for v in rows[column]] if column in rows else [None] * len(rows)
        out.append({"quantity": label, f"along increasing {series.varied}":
                    trend(series.values, values), "Section 5.2 of the paper": entry[paper]})
    return pd.DataFrame(out)


def comparison_section(conditions: Mapping[str, ComparedCondition], samples: pd.DataFrame | None,
                       summary: pd.DataFrame, overview: Figure | bytes | str | Path
                       ) -> Section:
    """The "Comparison of the conditions" section: ``overview``, the figure of all conditions
    (:func:`plot_conditions`), then per series of :func:`series_of` its figure and the trends
    of friction, Hopf point and fold against those of Section 5.2 of the paper."""
    blocks = [paragraph(
        "The identified lower-disc friction and the bifurcation diagrams of the conditions "
        "together, as in Figs. 14-17 of the paper: lines are the identified models, markers "
        "the measurements (dots: friction samples of the identification, ω_l > 0; x: constant "
        "velocity, o: max and min of the vibrations in the steady-state runs); one colour per "
        "condition; E, E', E'', ... the folds of the models.")]
    if not conditions:
        return Section(title="Comparison of the conditions", anchor="comparison",
                       blocks=(*blocks, paragraph("No valid condition to compare.")))
    blocks.append(figure_html(overview, caption="All conditions: (a) lower-disc friction "
                              "T_fl(ω_l), identified and measured; (b) bifurcation diagrams, "
                              "max and min of ω_l over the orbits against u_c, with the "
                              "experimental points; (c) periods.",
                              alt="friction and bifurcation diagrams of all conditions"))
    subsections = []
    for series in series_of(summary):
        figure = "Figs. 14-15" if series.varied == "normal force" else "Fig. 17"
        title = f"{series.varied.capitalize()} series at {series.fixed}"
        same = "temperature band" if series.varied == "normal force" else "normal force"
        sub = [paragraph(f"Conditions {', '.join(series.conditions)}: the same {same} "
                         f"({series.fixed}), different {series.varied} (cf. {figure}).")]
        if set(series.conditions) != set(conditions):  # else it is the figure above
            members = {n: conditions[n] for n in series.conditions if n in conditions}
            sub.append(figure_html(
                plot_conditions(members, samples, title=f"{title} (cf. {figure})"),
                caption=f"{title}: (a) lower-disc friction, (b) bifurcation diagrams with the "
                "experimental points, (c) periods.", alt=f"{series.varied} series at "
                f"{series.fixed}"))
        sub.append(html_table(series_table(series, summary),
                              caption=f"Trends along increasing {series.varied}"))
        subsections.append(Section(
            title=title, blocks=tuple(sub),
            anchor=f"comparison-{slug(series.varied)}-{slug(series.fixed)}"))
    return Section(title="Comparison of the conditions", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="comparison")


# -- provenance --------------------------------------------------------------------------------
def provenance_section(*, records: Sequence[Mapping[str, Any]],
                       checksums: Mapping[str, pd.DataFrame], config: Mapping[str, Any],
                       software: Mapping[str, str], commit: str, times: pd.DataFrame
                       ) -> Section:
    """The "Provenance" section: what produced the report.

    ``records``: the ``ingest.json`` of every condition folder (their data checksums);
    ``checksums``: per condition the files with size and SHA-256
    (:func:`stickslip.report.tracking.file_checksums`); ``config``: the resolved configuration;
    ``software``: :func:`stickslip.report.tracking.software_versions`; ``commit``:
    :func:`stickslip.report.tracking.git_commit`; ``times``:
    :func:`stickslip.report.tracking.stage_times`.
    """
    code = pd.DataFrame([{"item": "git commit", "value": commit},
                         *({"item": k, "value": v} for k, v in software.items())])
    overview = pd.DataFrame([{
        "condition": r["condition"],
        "status": "valid" if r["valid"] else "rejected",
        "files": len(checksums.get(r["condition"], ())),
        "bytes": int(checksums[r["condition"]]["bytes"].sum())
        if r["condition"] in checksums else None,
        "data checksum (SHA-256)": r["checksum"],
    } for r in records])
    raw_dirs = sorted({str(Path(r["folder"]).parent) for r in records if r.get("folder")})
    inputs = [paragraph(f"The condition folders of {', '.join(raw_dirs) or 'the raw data'}. "
                        "The data checksum is the SHA-256 "
                        "over the relative paths and the SHA-256 of every file of a folder; it "
                        "keys the condition in results/summary.csv."),
              html_table(overview, caption="Conditions",
                         nowrap=("condition", "data checksum (SHA-256)"))]
    for name, files in checksums.items():
        shown = files.assign(file=[Path(f).name for f in files["file"]])
        inputs.append(details(f"Files of {name} ({len(files)})",
                              html_table(shown, nowrap=("file", "sha256"))))
    rows = flatten_config(config)
    config_table = pd.DataFrame(rows, columns=["key", "value"])
    if times.empty:
        timing = [paragraph("No benchmark file found (benchmarks/out/).")]
    else:
        stages = times.groupby("stage", sort=False, as_index=False).agg(
            {"jobs": "sum", "wall time [s]": "sum", "CPU time [s]": "sum"})
        timing = [
            paragraph("Measured with Snakemake's benchmark directive on the expensive rules "
                      "(the others take seconds) when they last ran; wall times are summed "
                      "over a rule's jobs, which may have run in parallel. These numbers "
                      "change from run to run."),
            run_dependent(
                html_table(stages, caption="Time per stage", float_format="{:.3g}"),
                html_table(times, caption="Time per rule", float_format="{:.3g}")),
        ]
    return Section(title="Provenance", anchor="provenance", blocks=(paragraph(
        f"Code: stickslip {software.get('stickslip', '?')} at git commit "
        f"{short_commit(commit)}; Snakemake {software.get('snakemake', '?')}."),),
        subsections=(
            Section(title="Software", anchor="provenance-software",
                    blocks=(html_table(code, nowrap=("value",)),)),
            Section(title="Input data", anchor="provenance-inputs", blocks=tuple(inputs)),
            Section(title="Configuration", anchor="provenance-config", blocks=(
                paragraph("The configuration the workflow ran with, defaults of the schema "
                          "filled in (config/README.md describes every key)."),
                details(f"Configuration ({len(config_table)} keys)",
                        html_table(config_table, nowrap=("key",))))),
            Section(title="Time per stage", anchor="provenance-times", blocks=tuple(timing)),
        ))
