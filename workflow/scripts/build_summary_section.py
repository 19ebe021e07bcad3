# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Summary" section -> results/report/sections/summary.json."""

import logging

from stickslip.report.summary import summary_section
from stickslip.report.tracking import (
    changes_since_other_data,
    read_history_for_report,
    read_json_by_condition,
    read_summary,
)
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

summary = read_summary(snakemake.input.summary)
# A side file of summarise_conditions; one that cannot be read is shown in the section.
history, problem = read_history_for_report(snakemake.params.history)
if problem is not None:
    logging.error("the section shows no comparison with earlier runs: %s", problem)
changes = changes_since_other_data(summary, history)
section = summary_section(summary, read_json_by_condition(getattr(snakemake.input,
                                                                 "discrepancy", [])),
                          changes, history_entries=history["entry"].nunique(),
                          history_file=snakemake.params.history,
                          summary_file=snakemake.input.summary,
                          history_problem=None if problem is None else str(problem))
section.to_json(snakemake.output.section)
logging.info("wrote %s (%d conditions, %d changed values)", snakemake.output.section,
             len(summary), len(changes))
