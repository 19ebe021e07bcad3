# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""What the identified model of one condition gets wrong -> discrepancy.json, the extended
model's diagram, and what the figures show (discrepancy_evidence.csv,
discrepancy_timeseries.csv; drawn by plot_discrepancy)."""

import json
import logging
from pathlib import Path

from stickslip.discrepancy import run_condition
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])
inp, out = snakemake.input, snakemake.output


def main():
    result = run_condition(
        snakemake.params.folder, snakemake.params.loader, inp.model, inp.experiment,
        json.loads(Path(inp.experiment_summary).read_text()),
        json.loads(Path(inp.points).read_text()), snakemake.params.settings, out.document,
        out.extended, out.evidence, out.timeseries,
    )
    logging.info("verdict %s: %s", result.document["verdict"], result.document["summary"])


run_condition_job(main, stage="discrepancy", outputs=out, log_file=snakemake.log[0],
                  condition=snakemake.wildcards.condition,
                  upstream=[inp.model, inp.experiment_summary, inp.points])
