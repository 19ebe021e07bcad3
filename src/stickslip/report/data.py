"""The report's "Measured data" section: the conditions and runs the loader found (or
rejected)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from .html import Section, details, html_table, paragraph, slug


def data_section(records: Sequence[Mapping[str, Any]], raw_dir: str = "data/raw") -> Section:
    """The "Measured data" section: the conditions and runs the loader found (or rejected).

    ``records`` are the ``results/conditions/<condition>/ingest.json`` of every condition folder
    (:func:`stickslip.workflow.ingest_condition`).
    """
    if not records:
        return Section(title="Measured data", anchor="data", blocks=(paragraph(
            f"No condition folders were found in {raw_dir}. Add one folder per condition in "
            "the format of docs/data-format.md."),))
    overview = pd.DataFrame([{
        "condition": r["condition"],
        "status": "valid" if r["valid"] else f"REJECTED ({len(r['problems'])} problems)",
        "normal force [N]": r["info"]["normal_force_N"] if r["valid"] else None,
        "temperature [°C]": "–".join(f"{x:g}" for x in r["info"]["temperature_C"])
        if r["valid"] else None,
        "lubricant": r["info"]["lubricant"] if r["valid"] else None,
        "runs": len(r["runs"]),
        "identification": sum(x["purpose"] == "identification" for x in r["runs"]),
        "steady_state": sum(x["purpose"] == "steady_state" for x in r["runs"]),
        "checksum": r["checksum"][:12],
    } for r in records])
    blocks = [
        paragraph(f"Condition folders found in {raw_dir}, validated by the loader before any "
                  "computation. A rejected condition is not analysed and its earlier results "
                  "are deleted; its problems are listed below."),
        html_table(overview, caption="Conditions"),
    ]
    subsections = []
    for r in records:
        if r["valid"]:
            runs = pd.DataFrame(r["runs"])[["run", "purpose", "u_c", "start", "duration_s",
                                            "sample_rate_Hz", "n_samples", "started_at"]]
            runs = runs.rename(columns={"u_c": "u_c [V]", "duration_s": "duration [s]",
                                        "sample_rate_Hz": "sample rate [Hz]",
                                        "n_samples": "samples", "started_at": "started at"})
            known = ", ".join(f"{k} = {v:g}" for k, v in r["info"]["known"].items())
            sub_blocks = [paragraph(f"Known parameters: {known}."
                                    + (f" Notes: {r['info']['notes']}" if r["info"]["notes"]
                                       else "")),
                          details(f"Runs ({len(runs)}, in recorded order)",
                                  html_table(runs, float_format="{:.4g}"))]
        else:
            problems = pd.DataFrame({"problem": r["problems"]})
            deleted = r.get("deleted_stale_results") or []
            sub_blocks = [paragraph("This condition was rejected by the loader: fix the "
                                    "problems below and rerun. "
                                    + (f"Deleted {len(deleted)} stale result(s)." if deleted
                                       else "")),
                          html_table(problems, caption="Problems")]
        subsections.append(Section(title=f"Condition: {r['condition']}",
                                   blocks=tuple(sub_blocks),
                                   anchor=f"data-{slug(r['condition'])}"))
    return Section(title="Measured data", blocks=tuple(blocks), subsections=tuple(subsections),
                   anchor="data")


