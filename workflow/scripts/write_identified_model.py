# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""One condition's identified model -> params.json, friction_fit.csv, thresholds.json (its
figure: plot_friction_fit). A condition that could not be identified gets status placeholders
saying why."""

import json
from pathlib import Path

import pandas as pd

from stickslip.model import Parameters
from stickslip.thresholds import compute_thresholds
from stickslip.workflow import (
    failure_of,
    run_condition_job,
    setup_logging,
    write_status_outputs,
)

setup_logging(snakemake.log[0])

name = snakemake.wildcards.condition
document = json.loads(Path(snakemake.input.joint).read_text())["conditions"][name]


def main():
    Path(snakemake.output.params).write_text(json.dumps(document, indent=1) + "\n")
    params = Parameters.from_dict(document, name=name)
    samples = pd.read_csv(snakemake.input.samples)
    samples = samples[samples.condition == name]
    samples.to_csv(snakemake.output.friction_fit, index=False)
    thresholds = compute_thresholds(params).to_dict()
    Path(snakemake.output.thresholds).write_text(json.dumps(thresholds, indent=1) + "\n")


failed = failure_of(document)
if failed is not None:  # not identified: every output says why (params.json keeps the record)
    write_status_outputs(snakemake.output, {**failed, "log": snakemake.params.identify_log})
    Path(snakemake.output.params).write_text(json.dumps(
        {**document, "log": snakemake.params.identify_log}, indent=1) + "\n")
else:
    run_condition_job(main, stage="identification", outputs=snakemake.output,
                      log_file=snakemake.log[0], condition=name)
