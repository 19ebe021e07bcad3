# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The bifurcation diagram of one parameter set, friction variant or identified model, drawn from
its continuation.csv and points.json -> bifurcation.png (cf. Fig. 9)."""

import logging
from pathlib import Path

from stickslip.continuation import load_diagram
from stickslip.report.diagrams import plot_bifurcation_diagram
from stickslip.report.style import save_figure
from stickslip.workflow import run_condition_job, setup_logging

setup_logging(snakemake.log[0])

inp, out = snakemake.input, snakemake.output
condition = dict(snakemake.wildcards.items()).get("condition")


def main():
    table, points = load_diagram(Path(inp.points).parent)
    save_figure(plot_bifurcation_diagram(table, points), out.figure)
    logging.info("wrote %s", out.figure)


if condition is None:  # a configured parameter set or friction variant
    main()
else:  # one condition's identified model: a failed continuation gives a placeholder figure
    run_condition_job(main, stage="continuation", outputs=out, log_file=snakemake.log[0],
                      condition=condition, upstream=[inp.points])
