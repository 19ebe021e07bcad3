# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Bifurcation analysis" section -> results/report/sections/continuation.json."""

import logging
from pathlib import Path

import pandas as pd

from stickslip.continuation import load_diagram
from stickslip.report import with_failures
from stickslip.report.continuation import report_section
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

inp, par = snakemake.input, snakemake.params
diagrams = {n: load_diagram(Path(p).parent) for n, p in zip(par.parameter_sets, inp.points,
                                                             strict=True)}
variants = {n: load_diagram(Path(p).parent) for n, p in zip(par.variants, inp.variant_points,
                                                             strict=True)}
# Identified models per condition (results/conditions/<condition>/points.json), with the
# experiment (left out where it failed); conditions whose continuation failed are listed apart.
_, failed = split_failed(inp.condition_points)
_, failed_experiments = split_failed(inp.experiment_summaries)
conditions = {}
for p, e in zip(inp.condition_points, inp.experiments, strict=True):
    name = Path(p).parent.name
    if name not in failed:
        experiment = None if name in failed_experiments else pd.read_csv(e)
        conditions[name] = (*load_diagram(Path(p).parent), experiment)

section = report_section(diagrams, dict(zip(par.parameter_sets, inp.figures, strict=True)),
                         variants=variants, groups=par.groups,
                         amplitude_voltages=par.amplitude_voltages, conditions=conditions)
with_failures(section, failed, "continuation").to_json(snakemake.output.section)
logging.info("wrote %s (%d sets, %d variants, %d conditions)", snakemake.output.section,
             len(diagrams), len(variants), len(conditions))
