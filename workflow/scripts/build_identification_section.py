# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Identified models" section -> results/report/sections/identification.json."""

import json
from pathlib import Path

from stickslip.model import Parameters
from stickslip.report import with_failures
from stickslip.report.friction import plot_lower_friction_comparison
from stickslip.report.identification import identification_section
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

params, failed = split_failed(snakemake.input.params)
documents = {Path(p).parent.name: json.loads(Path(p).read_text()) for p in params}
figures = {Path(p).parent.parent.name: p for p in snakemake.input.figures
           if Path(p).parent.parent.name in documents}
models = {name: Parameters.from_dict(doc, name=name) for name, doc in documents.items()}
comparison = plot_lower_friction_comparison(models) if models else None
section = identification_section(documents, figures, comparison)
with_failures(section, failed, "identification").to_json(snakemake.output.section)
