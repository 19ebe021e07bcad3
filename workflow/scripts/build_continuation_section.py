# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The report's "Bifurcation analysis" section -> results/report/sections/continuation.json."""

import logging
from pathlib import Path

import pandas as pd

from stickslip.continuation import load_diagram, report_section
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

inp, par = snakemake.input, snakemake.params
diagrams = {n: load_diagram(Path(p).parent) for n, p in zip(par.parameter_sets, inp.points,
                                                             strict=True)}
variants = {n: load_diagram(Path(p).parent) for n, p in zip(par.variants, inp.variant_points,
                                                             strict=True)}
# Identified models per condition (results/conditions/<condition>/points.json), with the experiment.
conditions = {Path(p).parent.name: (*load_diagram(Path(p).parent), pd.read_csv(e))
              for p, e in zip(getattr(inp, "condition_points", []),
                              getattr(inp, "experiments", []), strict=True)}

section = report_section(diagrams, dict(zip(par.parameter_sets, inp.figures, strict=True)),
                         variants=variants, groups=par.groups,
                         amplitude_voltages=par.amplitude_voltages, conditions=conditions)
section.to_json(snakemake.output.section)
logging.info("wrote %s (%d sets, %d variants, %d conditions)", snakemake.output.section,
             len(diagrams), len(variants), len(conditions))
