# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The named causes' shared parameters tested and pooled across conditions ->
results/comparison/shared_parameters.json."""

import logging

from stickslip.discrepancy.pooling import pool_documents, write_shared
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

result = pool_documents(snakemake.input.documents)
write_shared(result, snakemake.output.shared)
for cause, entries in result["causes"].items():
    for name, entry in entries.items():
        logging.info("%s.%s: %s", cause, name, entry.get("sentence") or entry.get("reason"))
