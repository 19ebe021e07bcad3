# `snakemake` is defined by Snakemake's script preamble.
# ruff: noqa: F821
"""Thresholds of Section 4.1 for one parameter set -> thresholds.json, parameters.json."""

import json
import logging

from stickslip.model import parameter_set
from stickslip.thresholds import compute_thresholds
from stickslip.workflow import setup_logging

setup_logging(snakemake.log[0])

name = snakemake.wildcards.parameter_set
params = parameter_set(snakemake.params.spec, name=name)
logging.info("parameter set %r: %s", name, params.to_dict())

result = compute_thresholds(params).to_dict()
# The parameter set with units, under the key stickslip.report.DOCUMENTED_PARAMETERS_KEY.
if "parameters_with_units" in result:
    raise KeyError("Thresholds.to_dict() now has a 'parameters_with_units' key: rename ours")
result["parameters_with_units"] = params.to_documented_dict()

with open(snakemake.output.thresholds, "w") as fh:
    json.dump(result, fh, indent=2, allow_nan=False)
    fh.write("\n")
params.to_json(snakemake.output.parameters)
logging.info("wrote %s and %s", snakemake.output.thresholds, snakemake.output.parameters)
