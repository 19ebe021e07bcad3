# Helpers shared by the .smk files: parameter sets, wildcard constraints, the package's source
# files (inputs of every job that runs package code), params and the report's section files.
# No rules are defined here (Snakemake's linter wants functions and rules in separate files).

import copy
import importlib.util
import re
from pathlib import Path

from stickslip.config import check_config
from stickslip.logs import discover_conditions
from stickslip.model import PARAMETER_SETS as BUILTIN_PARAMETER_SETS
from stickslip.workflow import script_sources as _script_sources

# ---------------------------------------------------------------------------------------------
# Parameter sets
# ---------------------------------------------------------------------------------------------
#: Names of the configured parameter sets, in config order.
PARAMETER_SETS = list(config["parameter_sets"])


# Checks the schema cannot express (cross-key rules, files): raise naming every key to fix.
check_config(config)


# ---------------------------------------------------------------------------------------------
# Conditions: one sub-folder of the raw data folder each, found when the workflow starts. The
# folder is `raw` if given (`snakemake --config raw=PATH`, no file edited), else data.raw.
# ---------------------------------------------------------------------------------------------
RAW = Path(config.get("raw") or config["data"]["raw"])
CONDITIONS = discover_conditions(RAW)


wildcard_constraints:
    parameter_set="|".join(re.escape(name) for name in PARAMETER_SETS),
    condition="|".join(re.escape(name) for name in CONDITIONS) or "(?!)",


def condition_folder(wildcards):
    return str(RAW / wildcards.condition)


def files_of_condition(name):
    """Every file of a condition folder: a changed, added or removed run reruns its jobs."""
    folder = RAW / name
    return sorted(str(p) for p in folder.rglob("*") if p.is_file() and not p.name.startswith("."))


def condition_files(wildcards):
    return files_of_condition(wildcards.condition)


def loader_settings():
    """stickslip.logs.LoaderSettings as a mapping (the amplifier gives the voltage range)."""
    amp = config["amplifier"]
    return {**config.get("loader", {}), "u_range": [amp["u_min"], amp["u_max"]]}


def valid_conditions():
    """Conditions whose logs passed the loader (evaluated after the ingest checkpoints)."""
    import json

    valid = []
    for name in CONDITIONS:
        record = checkpoints.ingest_condition.get(condition=name).output.record
        if json.loads(Path(record).read_text())["valid"]:
            valid.append(name)
    return valid


def ingested_valid_conditions():
    """The conditions whose ingest record exists and says valid (outside the DAG: e.g. at the
    end of a run)."""
    import json

    records = (Path(f"results/conditions/{name}/ingest.json") for name in CONDITIONS)
    return [p.parent.name for p in records
            if p.is_file() and json.loads(p.read_text()).get("valid")]


def valid_ingest_records(wildcards):
    return [f"results/conditions/{name}/ingest.json" for name in valid_conditions()]


def valid_condition_folders(wildcards):
    return [str(RAW / name) for name in valid_conditions()]


def valid_condition_files(wildcards):
    return [f for name in valid_conditions() for f in files_of_condition(name)]


def valid_condition_outputs(pattern):
    """An input function: ``pattern`` (with ``{condition}``) for every valid condition."""

    def inputs(wildcards):
        return [pattern.format(condition=name) for name in valid_conditions()]

    return inputs


def identification_samples(wildcards):
    """The friction samples of the identification, when there is a valid condition to identify
    (with none, the identification does not run)."""
    if valid_conditions():
        return ["results/identification/friction_samples.csv"]
    return []


def parameter_spec(wildcards):
    """The config spec of a parameter set (params of the rules that resolve it)."""
    return copy.deepcopy(config["parameter_sets"][wildcards.parameter_set])


def parameter_file(wildcards):
    """The parameter file of a set given by path (an input, so edits rerun); else nothing."""
    spec = config["parameter_sets"][wildcards.parameter_set]
    if isinstance(spec, str) and spec not in BUILTIN_PARAMETER_SETS:
        return [spec]
    return []


# ---------------------------------------------------------------------------------------------
# Package sources: Snakemake does not rerun a script job when the package code it calls changes,
# so the jobs take the package's source files as inputs (mtime trigger): those of the modules
# the job's script imports and, transitively, theirs (stickslip.workflow.script_sources).
# ---------------------------------------------------------------------------------------------
PACKAGE_DIR = Path(importlib.util.find_spec("stickslip").origin).parent
SCRIPTS = Path(workflow.main_snakefile).parent / "workflow" / "scripts"
REPORT_TEMPLATES = sorted(str(p) for p in (PACKAGE_DIR / "report" / "templates").glob("*.j2"))


def script_sources(name, templates=False):
    """The package's source files that the workflow script ``name`` runs (with the report
    templates if ``templates``)."""
    files = _script_sources(SCRIPTS / f"{name}.py", PACKAGE_DIR)
    return files + (REPORT_TEMPLATES if templates else [])


# ---------------------------------------------------------------------------------------------
# Params
# ---------------------------------------------------------------------------------------------
def report_option(key):
    """A value of the ``report`` config block (defaults filled in by the schema)."""
    return config["report"][key]


def config_summary():
    """The configuration as shown in the report's header (a plain copy)."""
    return copy.deepcopy(dict(config))


# ---------------------------------------------------------------------------------------------
# Report sections: each stage's report rule writes results/report/sections/<stage>.json
# (stickslip.report.Section.to_json) and its .smk file appends <stage> here; the report shows
# them in the order the Snakefile includes the stages.
# ---------------------------------------------------------------------------------------------
REPORT_SECTIONS = []


def report_section_files():
    return [f"results/report/sections/{name}.json" for name in REPORT_SECTIONS]
