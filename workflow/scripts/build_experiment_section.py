# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Experimental bifurcation diagrams" section
-> results/report/sections/experiment.json."""

import json
import logging
from pathlib import Path

from stickslip.experiment import read_table
from stickslip.report import with_failures
from stickslip.report.experiment import experiment_section
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

inp = snakemake.input
_, failed = split_failed(inp.summaries)
experiments = {}
for table, summary, *figures in zip(inp.tables, inp.summaries, inp.diagrams, inp.periods,
                                    inp.timeseries, strict=True):
    if Path(summary).parent.name in failed:
        continue
    record = json.loads(Path(summary).read_text())
    experiments[record["condition"]] = {
        "table": read_table(table), "summary": record,
        "figures": dict(zip(("diagram", "period", "timeseries"), figures, strict=True)),
    }
section = with_failures(experiment_section(experiments), failed, "experiment")
section.to_json(snakemake.output.section)
logging.info("wrote %s (%d conditions, %d failed)", snakemake.output.section, len(experiments),
             len(failed))
