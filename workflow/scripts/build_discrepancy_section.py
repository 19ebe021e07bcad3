# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "What the model gets wrong" section -> results/report/sections/discrepancy.json."""

import json
import logging
from pathlib import Path

from stickslip.report import with_failures
from stickslip.report.discrepancy import report_section
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

inp = snakemake.input
_, failed = split_failed(inp.documents)
documents = {}
for doc, *figures in zip(inp.documents, inp.evidence, inp.diagrams, inp.timeseries,
                         strict=True):
    if Path(doc).parent.name in failed:
        continue
    record = json.loads(Path(doc).read_text())
    documents[record["condition"]] = (
        record, dict(zip(("evidence", "diagram", "timeseries"), figures, strict=True)))
shared = json.loads(Path(inp.shared).read_text())
section = with_failures(report_section(documents, shared), failed, "discrepancy")
section.to_json(snakemake.output.section)
logging.info("wrote %s (%d conditions, %d failed)", snakemake.output.section, len(documents),
             len(failed))
