# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Provenance" section -> results/report/sections/provenance.json."""

import json
import logging
from pathlib import Path

from stickslip.report.summary import provenance_section
from stickslip.report.tracking import checksums_by_condition, stage_times
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

inp, par = snakemake.input, snakemake.params
records = [json.loads(Path(p).read_text()) for p in inp.records]
section = provenance_section(
    records=records,
    checksums=checksums_by_condition(inp.files, {r["condition"]: r["folder"] for r in records}),
    config=par.config, software=par.software, commit=par.commit,
    times=stage_times(par.benchmarks, par.stages, par.known))
section.to_json(snakemake.output.section)
logging.info("wrote %s (commit %s)", snakemake.output.section, par.commit)
