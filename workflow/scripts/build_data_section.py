# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Measured data" section -> results/report/sections/data.json."""

import json
from pathlib import Path

from stickslip.report.data import data_section
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

records = [json.loads(Path(path).read_text()) for path in snakemake.input.records]
data_section(records, raw_dir=snakemake.params.raw).to_json(snakemake.output.section)
