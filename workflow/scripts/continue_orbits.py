# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""Bifurcation diagram of one parameter set, friction variant or identified model ->
continuation.csv and points.json (cf. Fig. 9; the figure is the rules plot_*bifurcation's)."""

import logging
from pathlib import Path

from stickslip.continuation import run_continuation
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])

wildcards = dict(snakemake.wildcards.items())
name = wildcards.get("variant") or wildcards.get("parameter_set") or wildcards["condition"]
# An identified model is an input file (results/conditions/<condition>/params.json), a set a
# config spec.
model = getattr(snakemake.input, "model", None)
spec = model or snakemake.params.spec
overrides = snakemake.params.overrides


def main():
    logging.info("parameter set %r: spec %r, friction overrides %r", name, spec, overrides)
    diagram = run_continuation(spec, name, snakemake.params.settings, overrides=overrides)
    diagram.write(Path(snakemake.output.table).parent)
    logging.info("wrote %s and %s", snakemake.output.table, snakemake.output.points)


if model is None:  # a configured parameter set: its failure is the configuration's, shown
    main()
else:  # one condition's identified model: its failure stays its own
    run_condition_job(main, stage="continuation", outputs=snakemake.output,
                      log_file=snakemake.log[0], condition=name, upstream=[model])
