# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Model and thresholds" section -> results/report/sections/model.json."""

import json
import logging
from pathlib import Path

from stickslip.report.model import model_section
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

names = snakemake.params.parameter_sets
files = zip(names, snakemake.input.thresholds, strict=True)
thresholds = {name: json.loads(Path(path).read_text()) for name, path in files}
figures = dict(zip(names, snakemake.input.figures, strict=True))

section = model_section(thresholds, figures)
section.to_json(snakemake.output.section)
logging.info("wrote %s (%d parameter sets)", snakemake.output.section, len(names))
