# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Comparison of the conditions" section (Figs. 14-17) -> its JSON and the figure
of all conditions."""

import logging
from pathlib import Path

import pandas as pd

from stickslip.report import save_png
from stickslip.report.summary import comparison_section, load_compared, plot_conditions
from stickslip.report.tracking import read_summary
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

inp, out = snakemake.input, snakemake.output
summary = read_summary(inp.summary)
# Conditions without an identified model or diagram are left out (their sections say why).
_, failed = split_failed([*inp.params, *inp.points])
_, failed_experiments = split_failed(inp.experiment_summaries)
shown = [name for name in summary["condition"] if name not in failed]


def of_shown(paths):
    return [p for p in paths if Path(p).parent.name in shown]


conditions = load_compared(of_shown(inp.params), of_shown(inp.points),
                           [p for p in of_shown(inp.experiments)
                            if Path(p).parent.name not in failed_experiments], order=shown)
samples = pd.read_csv(inp.samples[0]) if inp.samples else None
overview = plot_conditions(conditions, samples, title="All conditions (cf. Figs. 14-17)")
save_png(overview, out.figure)
comparison_section(conditions, samples, summary, out.figure).to_json(out.section)
logging.info("wrote %s and %s (%d conditions)", out.section, out.figure, len(conditions))
