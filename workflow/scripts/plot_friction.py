# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The friction models of one parameter set (Fig. 5) -> friction.png."""

import logging

from stickslip.model import Parameters
from stickslip.plotting import plot_friction_laws, save_figure

logging.basicConfig(
    filename=snakemake.log[0],
    filemode="w",
    level=logging.INFO,
    format="%(asctime)s %(name)s %(levelname)s: %(message)s",
)
logging.captureWarnings(True)

params = Parameters.load(snakemake.input.parameters)
fig = plot_friction_laws(params, omega_max=snakemake.params.omega_max)
save_figure(fig, snakemake.output.figure)
logging.info("wrote %s", snakemake.output.figure)
