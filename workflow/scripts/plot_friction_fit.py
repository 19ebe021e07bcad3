# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""One condition's measured lower-disc friction with its identified law (Figs. 5b, 14) from
params.json and friction_fit.csv -> figures/friction_fit.png. A condition that could not be
identified gets a placeholder."""

import json
from pathlib import Path

import pandas as pd

from stickslip.model import Parameters
from stickslip.report.friction import plot_friction_fit
from stickslip.report.style import save_figure
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])
inp, name = snakemake.input, snakemake.wildcards.condition


def main():
    params = Parameters.from_dict(json.loads(Path(inp.params).read_text()), name=name)
    samples = pd.read_csv(inp.friction_fit)
    save_figure(plot_friction_fit(samples, params), snakemake.output.figure)


run_condition_job(main, stage="identification", outputs=snakemake.output,
                  log_file=snakemake.log[0], condition=name, upstream=[inp.params])
