# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""What the identified model of one condition gets wrong -> discrepancy.json, the extended
model's diagram and the figures."""

import json
import logging
from pathlib import Path

from stickslip.continuation import load_diagram
from stickslip.discrepancy import run_condition
from stickslip.logs import load_condition
from stickslip.report.discrepancy import (
    plot_before_after,
    plot_evidence,
    plot_timeseries_comparison,
)
from stickslip.report.style import save_figure
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])
inp, out = snakemake.input, snakemake.output


def main():
    table, points = load_diagram(Path(inp.continuation).parent)
    result = run_condition(
        snakemake.params.folder, snakemake.params.loader, inp.model, inp.experiment,
        json.loads(Path(inp.experiment_summary).read_text()), points,
        snakemake.params.settings, out.document, out.extended,
    )
    logging.info("verdict %s: %s", result.document["verdict"], result.document["summary"])
    save_figure(plot_evidence(result), out.evidence)
    from stickslip.experiment import read_table
    save_figure(plot_before_after(result, table, points, read_table(inp.experiment)),
                out.diagram)
    condition = load_condition(snakemake.params.folder, snakemake.params.loader)
    save_figure(plot_timeseries_comparison(result, condition), out.timeseries)


run_condition_job(main, stage="discrepancy", outputs=out, log_file=snakemake.log[0],
                  condition=snakemake.wildcards.condition,
                  upstream=[inp.model, inp.experiment_summary, inp.points])
