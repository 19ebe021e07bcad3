# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "What the model gets wrong" section -> results/report/sections/discrepancy.json."""

import json
import logging
from pathlib import Path

from stickslip.discrepancy import report_section
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

inp = snakemake.input
documents = {}
for doc, *figures in zip(inp.documents, inp.evidence, inp.diagrams, inp.timeseries,
                         strict=True):
    record = json.loads(Path(doc).read_text())
    documents[record["condition"]] = (
        record, dict(zip(("evidence", "diagram", "timeseries"), figures, strict=True)))
report_section(documents).to_json(snakemake.output.section)
logging.info("wrote %s (%d conditions)", snakemake.output.section, len(documents))
