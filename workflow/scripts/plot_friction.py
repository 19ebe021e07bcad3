# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The friction models of one parameter set (Fig. 5) -> friction.png."""

import logging

from stickslip.model import Parameters
from stickslip.report.friction import plot_friction_laws
from stickslip.report.style import save_figure
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

params = Parameters.load(snakemake.input.parameters)
fig = plot_friction_laws(params, omega_max=snakemake.params.omega_max)
save_figure(fig, snakemake.output.figure)
logging.info("wrote %s", snakemake.output.figure)
