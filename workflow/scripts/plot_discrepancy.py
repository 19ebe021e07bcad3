# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The discrepancy figures of one condition from its result files: the evidence for the
verdict, the diagram before and after, the time series. A condition whose diagnosis failed
gets placeholders."""

import json
from pathlib import Path

import pandas as pd

from stickslip.continuation import load_diagram
from stickslip.discrepancy.evidence import read_evidence, read_timeseries
from stickslip.experiment import read_table
from stickslip.report.discrepancy import (
    plot_before_after,
    plot_evidence,
    plot_timeseries_comparison,
)
from stickslip.report.style import save_figure
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])
inp, out, name = snakemake.input, snakemake.output, snakemake.wildcards.condition


def main():
    document = json.loads(Path(inp.document).read_text())
    table, points = load_diagram(Path(inp.continuation).parent)
    extended = pd.read_csv(inp.extended, keep_default_na=False, na_values=[""],
                           dtype={"branch": str, "kind": str, "orbit": str, "label": str})
    save_figure(plot_evidence(document, read_evidence(inp.evidence)), out.evidence)
    save_figure(plot_before_after(document, extended, table, points, read_table(inp.experiment)),
                out.diagram)
    save_figure(plot_timeseries_comparison(document, read_timeseries(inp.timeseries)),
                out.timeseries)


run_condition_job(main, stage="discrepancy", outputs=out, log_file=snakemake.log[0],
                  condition=name, upstream=[inp.document, inp.points])
