# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""Identify every valid condition's model -> results/identification/{joint.json, ...csv}."""

import json
from pathlib import Path

from stickslip.identify import (
    IdentificationSettings,
    friction_fit_table,
    identify,
    result_document,
)
from stickslip.logs import load_condition
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

settings = IdentificationSettings.from_mapping(snakemake.params.settings)
folders = snakemake.params.folders
conditions = [load_condition(folder, snakemake.params.loader) for folder in folders]
result = identify(conditions, settings)
Path(snakemake.output.joint).write_text(json.dumps(result_document(result, settings), indent=1))
friction_fit_table(result).to_csv(snakemake.output.samples, index=False)
