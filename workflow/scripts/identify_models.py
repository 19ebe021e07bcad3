# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""Identify every valid condition's model -> results/identification/{joint.json, ...csv}.
Conditions that cannot be identified are recorded as such; if the identification as a whole
fails, every condition is recorded as failed with the error (the report says so)."""

import json
import logging
import traceback
from pathlib import Path

import pandas as pd

from stickslip.identify import (
    FRICTION_SAMPLE_COLUMNS,
    IdentificationSettings,
    friction_fit_table,
    identify,
    result_document,
)
from stickslip.logs import load_condition
from stickslip.workflow import FAILED, setup_logging, status_document

setup_logging(snakemake.log[0])

settings = IdentificationSettings.from_mapping(snakemake.params.settings)
folders = snakemake.params.folders
conditions = [load_condition(folder, snakemake.params.loader) for folder in folders]
try:
    result = identify(conditions, settings, threads=snakemake.threads)
    document, samples = result_document(result, settings), friction_fit_table(result)
except Exception as err:  # noqa: BLE001 - recorded for every condition, shown in the report
    logging.error("the identification failed:\n%s", traceback.format_exc())
    record = status_document(FAILED, "identification", f"{type(err).__name__}: {err}",
                             snakemake.log[0])
    document = {"settings": snakemake.params.settings,
                "conditions": {c.id: {**record, "condition": c.id} for c in conditions}}
    samples = pd.DataFrame(columns=list(FRICTION_SAMPLE_COLUMNS))
Path(snakemake.output.joint).write_text(json.dumps(document, indent=1))
samples.to_csv(snakemake.output.samples, index=False)
