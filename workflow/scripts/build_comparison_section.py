# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Comparison of the conditions" section (Figs. 14-17) -> its JSON and the figure
of all conditions."""

import logging

import pandas as pd

from stickslip.report import save_png
from stickslip.summary import comparison_section, load_compared, plot_conditions
from stickslip.tracking import read_summary
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

inp, out = snakemake.input, snakemake.output
summary = read_summary(inp.summary)
conditions = load_compared(inp.params, inp.points, inp.experiments, order=summary["condition"])
samples = pd.read_csv(inp.samples)
overview = plot_conditions(conditions, samples, title="All conditions (cf. Figs. 14-17)")
save_png(overview, out.figure)
comparison_section(conditions, samples, summary, out.figure).to_json(out.section)
logging.info("wrote %s and %s (%d conditions)", out.section, out.figure, len(conditions))
