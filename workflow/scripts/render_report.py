# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The sections of all stages -> the self-contained reports/report.html."""

import logging

from stickslip.report import write_report
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

write_report(
    snakemake.output.html,
    title=snakemake.params.title,
    sections=snakemake.input.sections,
    commit=snakemake.params.commit,
)
logging.info("wrote %s from %d sections", snakemake.output.html, len(snakemake.input.sections))
