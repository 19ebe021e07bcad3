# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The experimental bifurcation diagram of one condition (Section 5.1) -> experiment.csv,
experiment_summary.json and the traces of the runs Fig. 13 shows, experiment_timeseries.csv
(the figures: plot_experiment)."""

import logging

from stickslip.experiment import ExperimentSettings, analyse_condition, write_outputs
from stickslip.logs import load_condition
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])


def main():
    options = dict(snakemake.params.settings)
    condition = load_condition(snakemake.params.folder, snakemake.params.loader)
    result = analyse_condition(condition, ExperimentSettings.from_mapping(options))
    out = snakemake.output
    write_outputs(result, out.table, out.summary, out.timeseries,
                  timeseries_u_c=options["timeseries_u_c"],
                  timeseries_count=options["timeseries_count"])
    summary = result.summary
    logging.info("%s: %d runs, %d settled; no vibration above: %s V; co-existence: %s V",
                 result.condition, summary["runs"], summary["settled_runs"],
                 summary["no_vibration_above"]["value"], summary["coexistence"]["value"])


run_condition_job(main, stage="experiment", outputs=snakemake.output,
                  log_file=snakemake.log[0], condition=snakemake.wildcards.condition)
