# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The sections of all stages -> the self-contained reports/report.html."""

import logging

from stickslip.report import write_report

logging.basicConfig(
    filename=snakemake.log[0],
    filemode="w",
    level=logging.INFO,
    format="%(asctime)s %(name)s %(levelname)s: %(message)s",
)
logging.captureWarnings(True)

write_report(
    snakemake.output.html,
    title=snakemake.params.title,
    sections=snakemake.input.sections,
    config=snakemake.params.config,
)
logging.info("wrote %s from %d sections", snakemake.output.html, len(snakemake.input.sections))
