# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The conditions' key results -> results/summary.csv; appends changed rows to the history.

A history that cannot be read is left as it is (nothing appended) and the job still succeeds:
the error is logged here and shown in the report's summary (stickslip.report.tracking.read_history).
"""

import logging

from stickslip.report.tracking import (
    HistoryError,
    append_history,
    collect_results,
    summary_frame,
    write_summary,
)
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

inp = snakemake.input
results = collect_results(inp.records, inp.params, inp.thresholds, inp.points, inp.experiments,
                          getattr(inp, "discrepancy", []))
summary = summary_frame(results)
write_summary(summary, snakemake.output.summary)
try:
    entry = append_history(summary, snakemake.params.history)
except HistoryError as err:
    logging.error("wrote %s (%d conditions); appended nothing to the history: %s",
                  snakemake.output.summary, len(summary), err)
else:
    logging.info("wrote %s (%d conditions); %s", snakemake.output.summary, len(summary),
                 f"history entry {entry} appended to {snakemake.params.history}" if entry
                 else f"nothing changed since the latest entry of {snakemake.params.history}")
