"""The report's "Bifurcation analysis" section (Sections 4.2-4.3 of the paper, Figs. 9-12),
built from the result files of the continuation stage.

Its input is read by :func:`stickslip.continuation.load_diagram` (``continuation.csv``,
``points.json``) and ``experiment.csv``; the figures come from :mod:`stickslip.report.diagrams`.

- :func:`report_section` -- the section: a summary table of every set, per parameter set its
  diagram, points and branches, the friction variants overlaid (Figs. 10-11) with the
  quantities whose ordering Section 4.3 discusses, per condition the identified model's diagram
  with the experimental one (Fig. 12);
- its tables: :func:`diagram_summary_table`, :func:`points_table`, :func:`branches_table`,
  :func:`variants_table` (with :func:`amplitude_at` and :func:`same_order`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..model import Parameters
from ..results import KIND_PERIODIC, ORBIT_WORDS
from .diagrams import (
    diagram_branches,
    plot_bifurcation_diagram,
    plot_experiment_overlay,
    plot_overlay,
    stability_runs,
)
from .html import Section, details, figure_html, html_table, paragraph


def points_table(points: Mapping[str, Any]) -> pd.DataFrame:
    """The labelled points A-E and the grazing orbits of one diagram."""
    rows = []
    for key in "ABCDE":
        e = points.get(key) or {}
        rows.append({"point": key, "type": e.get("type") or "absent",
                     "u_c [V]": e.get("u_c"), "omega_l [rad/s]": e.get("omega_l"),
                     "period [s]": e.get("period"),
                     "note": e.get("absent_reason") or e.get("description", "")})
    for g in points.get("grazing", []):
        rows.append({"point": "grazing", "type": "grazing orbit", "u_c [V]": g["u_c"],
                     "omega_l [rad/s]": g["omega_l"], "period [s]": g.get("period"),
                     "note": "end of branch " + ", ".join(g.get("branches", []))})
    return pd.DataFrame(rows)


def branches_table(table: pd.DataFrame, points: Mapping[str, Any]) -> pd.DataFrame:
    """One row per branch of a diagram: kind, voltage range, stability, how it started and
    ended (``points.json``'s ``branches``)."""
    rows = []
    info = points.get("branches", {})
    for name, df in diagram_branches(table):
        extra = info.get(name, {})
        rows.append({"branch": name, "kind": df.kind.iloc[0],
                     "orbit": (ORBIT_WORDS.get(df.orbit.iloc[0], df.orbit.iloc[0])
                               if df.kind.iloc[0] == KIND_PERIODIC else ""),
                     "u_c from [V]": float(df.u_c.min()), "u_c to [V]": float(df.u_c.max()),
                     "rows": len(df), "stable": "yes" if df.stable.all() else (
                         "no" if not df.stable.any() else "partly"),
                     "max |multiplier|": float(df.max_abs_multiplier.max())
                     if df.kind.iloc[0] == KIND_PERIODIC else math.nan,
                     "started at": extra.get("start", ""), "ended at": extra.get("end", "")})
    return pd.DataFrame(rows)


def diagram_summary_table(diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]]
                  ) -> pd.DataFrame:
    """One row per set: the voltages of A-E, the check of B and C against the criterion
    (10)-(11) of :mod:`stickslip.thresholds`, u_g2, cost (map evaluations)."""
    rows = []
    for name, (_, pts) in diagrams.items():
        checks = pts.get("checks", {})
        row: dict[str, Any] = {"set": name}
        for key in "ABCDE":
            row[f"{key} [V]"] = (pts.get(key) or {}).get("u_c")
        for key, ref in (("B", "u_h1"), ("C", "u_h2")):
            u, r = row[f"{key} [V]"], checks.get(ref)
            row[f"|{key} - {ref}| [V]"] = abs(u - r) if u is not None and r is not None else None
        row["u_g2 [V]"] = checks.get("u_g2")
        stats = pts.get("statistics", {})
        row["orbits"] = stats.get("orbits")
        row["map evaluations"] = stats.get("map_evaluations")
        rows.append(row)
    return pd.DataFrame(rows)


def amplitude_at(table: pd.DataFrame, u: float) -> float | None:
    """Largest ``omega_max`` of the stable orbits at ``u`` (linear interpolation along each
    stable periodic branch); None if there is none."""
    best = None
    for _, df in diagram_branches(table[table.kind == KIND_PERIODIC]):
        for stable, run in stability_runs(df):
            if not stable or len(run) < 2:
                continue
            us, ws = run.u_c.to_numpy(), run.omega_max.to_numpy()
            for a in range(len(us) - 1):
                lo, hi = sorted((us[a], us[a + 1]))
                if lo <= u <= hi and hi > lo:
                    w = ws[a] + (ws[a + 1] - ws[a]) * (u - us[a]) / (us[a + 1] - us[a])
                    best = w if best is None else max(best, w)
    return best


def variants_table(group: Mapping[str, Any],
                   diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
                   voltages: Sequence[float]) -> pd.DataFrame:
    """Per set of a variant group (base first): E, the amplitude of the stable orbits at
    ``voltages`` and u_g2 -- the quantities whose ordering Section 4.3 discusses."""
    rows = []
    for name in [group["base"], *group["variants"]]:
        table, pts = diagrams[name]
        row: dict[str, Any] = {"set": name, "E [V]": (pts.get("E") or {}).get("u_c")}
        for u in voltages:
            row[f"omega_max at {u:g} V [rad/s]"] = amplitude_at(table, u)
        row["u_g2 [V]"] = pts.get("checks", {}).get("u_g2")
        rows.append(row)
    return pd.DataFrame(rows)


def same_order(df: pd.DataFrame) -> bool:
    """Whether every numeric column of :func:`variants_table` orders the sets the same way."""
    cols = [c for c in df.columns if c != "set"]
    values = df[cols].to_numpy(dtype=float)
    if np.isnan(values).any():
        return False
    orders = {tuple(np.argsort(values[:, j], kind="stable")) for j in range(values.shape[1])}
    return len(orders) == 1


def report_section(
    diagrams: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]],
    figures: Mapping[str, Figure | bytes | str | Path],
    *,
    variants: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any]]] | None = None,
    groups: Mapping[str, Mapping[str, Any]] | None = None,
    amplitude_voltages: Sequence[float] = (1.0, 3.0),
    conditions: Mapping[str, tuple[pd.DataFrame, Mapping[str, Any], pd.DataFrame | None]]
    | None = None,
) -> Section:
    """The report's "Bifurcation analysis" section.

    ``diagrams``: ``{set: (table, points)}`` of the config's parameter sets (as read by
    :func:`stickslip.continuation.load_diagram`), ``figures``: their Fig. 9 figures
    (``bifurcation.png``); ``variants`` and ``groups``: the
    friction variants' diagrams and ``{group: {base, title, variants}}`` (Figs. 10-11, drawn
    here); ``conditions``: ``{condition: (table, points, experiment or None)}`` for the
    identified models, overlaid with the experimental diagram (Fig. 12).
    """
    variants = dict(variants or {})
    groups = dict(groups or {})
    blocks = [
        paragraph(
            "Equilibria and periodic orbits of model (1)-(4) followed in the constant input "
            "voltage u_c (Sections 4.2-4.3 of the paper). Orbits are computed by shooting on "
            "the exact non-smooth flow: a stick-slip orbit is a fixed point of the "
            "one-dimensional map from one break-away of the lower disc to the next, an orbit "
            "without stick a fixed point of the Poincare map at the minimum of omega_l; both "
            "are followed by pseudo-arclength continuation, through the folds and the grazing "
            "orbits (touching omega_l = 0) where the two families meet. Floquet multipliers "
            "are the eigenvalues of these maps' Jacobians (finite differences of the exact "
            "event-driven flow, which include the saltation at every mode switch). Stable "
            "branches solid, unstable dashed."
        ),
        html_table(diagram_summary_table({**diagrams, **variants}),
                   caption="Labelled points of Fig. 9 per parameter set: A = u_E (eq. 7), B "
                   "and C Hopf points (checked against u_h1, u_h2 of criterion (10)-(11)), D "
                   "and E the lowest and highest fold of the periodic orbits; u_g2 (eq. 17) "
                   "bounds E from above.", float_format="{:.6g}"),
    ]
    subsections = []
    for name, (table, pts) in diagrams.items():
        sub = [figure_html(figures[name],
                           caption=f"Bifurcation diagram of parameter set '{name}' (cf. Fig. "
                           "9): max and min of omega_l over the orbits and omega_eq of the "
                           "equilibria; (b) around A, B and D; (c) periods.",
                           alt=f"bifurcation diagram, {name}"),
               html_table(points_table(pts), caption="Labelled points",
                          float_format="{:.7g}"),
               details("Branches", html_table(branches_table(table, pts)))]
        if pts.get("notes"):
            sub.append(paragraph("Notes: " + "; ".join(pts["notes"])))
        subsections.append(Section(title=f"Parameter set: {name}", blocks=tuple(sub),
                                   anchor=f"continuation-{name}"))
    if groups:
        sub_blocks = [paragraph(
            "Section 4.3: the friction at the lower disc changed on a base set, the rest of "
            "the model kept. The paper concludes that lower negative damping and higher "
            "viscous friction move the fold E to lower voltages and lower the amplitude of "
            "the stick-slip vibrations, and that u_g2 orders the sets the same way.")]
        every = {**diagrams, **variants}
        for group, entry in groups.items():
            names = [entry["base"], *entry["variants"]]
            sets = {n: every[n] for n in names}
            params = {n: Parameters.from_dict(every[n][1]["parameters"], name=n) for n in names}
            fig = plot_overlay(sets, params, title=f"{entry.get('title', group)}: "
                               + ", ".join(f"{n}" for n in names))
            df = variants_table(entry, every, amplitude_voltages)
            ordered = same_order(df)
            sub_blocks += [
                figure_html(fig, caption=f"{entry.get('title', group)}: (a) friction at the "
                            "lower disc, (b) bifurcation diagrams (E of each set marked), "
                            "(c) periods. Colours in the order of the table.",
                            alt=f"friction variants {group}"),
                html_table(df, caption=f"{entry.get('title', group)}: fold E, amplitude of "
                           "the stable orbits, u_g2", float_format="{:.5g}"),
                paragraph(f"E, the amplitudes and u_g2 order the sets "
                          f"{'the same way, as the paper concludes' if ordered else 'differently'}"
                          "."),
            ]
        subsections.append(Section(title="Friction variants (Section 4.3)",
                                   blocks=tuple(sub_blocks), anchor="continuation-variants"))
    for cond, (table, pts, experiment) in dict(conditions or {}).items():
        sub = []
        if experiment is not None:
            sub.append(figure_html(plot_experiment_overlay(table, pts, experiment,
                                                           title=f"Condition {cond}: "
                                                           "identified model and experiment"),
                                   caption="Numerical diagram of the identified model (lines) "
                                   "and the experimental one (x: constant velocity, o: max and "
                                   "min of vibrations), cf. Fig. 12.", alt=f"Fig. 12, {cond}"))
        else:
            sub.append(figure_html(plot_bifurcation_diagram(table, pts), alt=f"diagram, {cond}"))
        sub.append(html_table(points_table(pts), caption="Labelled points",
                              float_format="{:.7g}"))
        subsections.append(Section(title=f"Condition: {cond}", blocks=tuple(sub),
                                   anchor=f"continuation-condition-{cond}"))
    return Section(title="Bifurcation analysis", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="continuation")
