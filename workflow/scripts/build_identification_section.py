# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Identified models" section -> results/report/sections/identification.json."""

import json
from pathlib import Path

from stickslip.model import Parameters
from stickslip.plotting import plot_lower_friction_comparison
from stickslip.report import identification_section
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

documents = {Path(p).parent.name: json.loads(Path(p).read_text()) for p in snakemake.input.params}
figures = {Path(p).parent.parent.name: p for p in snakemake.input.figures}
models = {name: Parameters.from_dict(doc, name=name) for name, doc in documents.items()}
comparison = plot_lower_friction_comparison(models) if models else None
section = identification_section(documents, figures, comparison)
section.to_json(snakemake.output.section)
