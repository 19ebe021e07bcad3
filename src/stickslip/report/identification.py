"""The report's "Identified models" section."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from .html import Section, details, figure_html, html_table, paragraph, slug


def identification_section(documents: Mapping[str, Mapping[str, Any]],
                           fit_figures: Mapping[str, Figure | bytes | str | Path],
                           comparison_figure: Figure | bytes | str | Path | None) -> Section:
    """The "Identified models" section: per condition the parameter table with standard errors
    and 95 % intervals, fit statistics, warnings, and the measured friction with the fitted law
    (Figs. 5, 14, 17); all conditions' lower-disc friction on one plot.

    ``documents`` maps condition names to their ``params.json`` documents
    (:meth:`stickslip.identify.IdentificationResult.to_dict`).
    """
    if not documents:
        return Section(title="Identified models", anchor="identification", blocks=(paragraph(
            "No valid condition to identify a model from."),))
    blocks = [paragraph(
        "Parameters of model (1)-(4) identified from each condition's logs by nonlinear least "
        "squares: a weak-form equation-error fit (no differentiated encoder signals), refined by "
        "multiple shooting of the exact simulator over the slip phases (stickslip.identify). "
        "Parameters marked shared are estimated jointly from all conditions that may share "
        "them (a condition whose drive-side estimates disagree with the others' is "
        "quarantined and identified alone); a parameter the data do not determine is held at "
        "a documented value and marked undetermined, without a standard error. Standard errors "
        "are the larger of the Jacobian estimate and a block bootstrap over slip phases; "
        "intervals are value ± 1.96 standard errors.")]
    summary = pd.DataFrame([
        {"condition": name,
         **{key: doc["parameters"][key]["value"] for key in ("T_sl", "T_cl", "omega_sl",
                                                              "delta_sl", "b_l")},
         "rms θ_l [counts]": doc["statistics"].get("rms_theta_l_counts"),
         "warnings": len(doc["warnings"])}
        for name, doc in documents.items()])
    blocks.append(html_table(summary, caption="Lower-disc friction by condition (eq. 4)"))
    if comparison_figure is not None:
        blocks.append(figure_html(comparison_figure, caption="Identified lower-disc friction "
                                  "T_cl(ω_l) of all conditions (cf. Figs. 14 and 17).",
                                  alt="lower-disc friction of all conditions"))
    subsections = []
    for name, doc in documents.items():
        rows = []
        for key, entry in doc["parameters"].items():
            rows.append({
                "parameter": key, "value": entry["value"], "unit": entry["unit"],
                "standard error": entry.get("standard_error"),
                "95 % interval": (f"[{entry['ci95'][0]:.5g}, {entry['ci95'][1]:.5g}]"
                                  if entry.get("ci95") else None),
                "status": entry.get("status", ""),
                "SE Jacobian": entry.get("standard_error_jacobian"),
                "SE bootstrap": entry.get("standard_error_bootstrap"),
            })
        stats = pd.DataFrame([{"statistic": k, "value": v}
                              for k, v in doc["statistics"].items()])
        sub_blocks = []
        if doc.get("estimated"):
            sub_blocks.append(paragraph(
                f"Estimated {doc['estimated']}"
                + (f": {doc['quarantine_reason']}." if doc.get("quarantine_reason") else ".")))
        sub_blocks.append(html_table(pd.DataFrame(rows), caption="Identified parameters"))
        if doc.get("undetermined"):
            held = pd.DataFrame([{"parameter": key, "held at": doc["parameters"][key]["value"],
                                  "because": doc["parameters"][key].get("held_at", ""),
                                  "why not determined": why}
                                 for key, why in doc["undetermined"].items()])
            sub_blocks.append(html_table(held, caption="Not determined by the data: held, not "
                                         "estimated (no standard error)"))
        if doc["warnings"]:
            sub_blocks.append(html_table(pd.DataFrame({"warning": doc["warnings"]}),
                                         caption="Warnings"))
        if name in fit_figures:
            sub_blocks.append(figure_html(fit_figures[name], caption=(
                f"Lower-disc friction of {name}: measured samples (φ-weighted window means "
                "of the friction torque from the equation of motion) and the identified law "
                "with its static interval."), alt=f"friction fit, {name}"))
        sub_blocks.append(details("Fit statistics", html_table(stats)))
        subsections.append(Section(title=f"Condition: {name}", blocks=tuple(sub_blocks),
                                   anchor=f"identification-{slug(name)}"))
    return Section(title="Identified models", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="identification")
