# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""Validate one condition folder -> results/conditions/<condition>/ingest.json."""

import json
from pathlib import Path

from stickslip.workflow import ingest_condition, setup_logging

setup_logging(snakemake.log[0])

record = ingest_condition(
    snakemake.params.folder,
    snakemake.params.settings,
    results_dir=Path(snakemake.output.record).parent,
    on_invalid=snakemake.params.on_invalid,
)
Path(snakemake.output.record).write_text(json.dumps(record, indent=1) + "\n")
