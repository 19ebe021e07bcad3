# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""The named causes' shared parameters tested and pooled across conditions ->
results/comparison/shared_parameters.json."""

import json
import logging
from pathlib import Path

from stickslip.discrepancy.pooling import pool_shared
from stickslip.results import to_jsonable
from stickslip.workflow import setup_logging, split_failed

setup_logging(snakemake.log[0])

ok, failed = split_failed(snakemake.input.documents)
documents = {}
for path in ok:
    doc = json.loads(Path(path).read_text())
    documents[doc["condition"]] = doc
result = {**pool_shared(documents), "failed_conditions": sorted(failed)}
out = Path(snakemake.output.shared)
out.parent.mkdir(parents=True, exist_ok=True)
out.write_text(json.dumps(to_jsonable(result), indent=2, allow_nan=False) + "\n")
for cause, entries in result["causes"].items():
    for name, entry in entries.items():
        logging.info("%s.%s: %s", cause, name, entry.get("sentence") or entry.get("reason"))
