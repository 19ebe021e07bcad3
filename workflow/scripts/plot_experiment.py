# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The experiment's figures of one condition from its result files: the measured bifurcation
diagram, the periods and the time series (cf. Figs. 12a, 12b, 13). A condition whose
experiment failed gets placeholders."""

import json
from pathlib import Path

from stickslip.experiment import read_table, read_timeseries
from stickslip.report.experiment import plot_measured_diagram, plot_periods, plot_timeseries
from stickslip.report.style import save_figure
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])
inp, out, name = snakemake.input, snakemake.output, snakemake.wildcards.condition


def main():
    table, summary = read_table(inp.table), json.loads(Path(inp.summary).read_text())
    title = f"condition {name}"
    save_figure(plot_measured_diagram(table, summary, "Measured bifurcation diagram "
                                      f"(cf. Fig. 12a), {title}"), out.diagram)
    save_figure(plot_periods(table, summary, "Period of the limit cycles (cf. Fig. 12b), "
                             + title), out.period)
    save_figure(plot_timeseries(table, read_timeseries(inp.timeseries), "Measured lower-disc "
                                f"velocity (cf. Fig. 13), {title}"), out.timeseries)


run_condition_job(main, stage="experiment", outputs=out, log_file=snakemake.log[0],
                  condition=name, upstream=[inp.summary])
