"""Workflow tests: dry run and lint of the shipped workflow, the config schema, and an end-to-end
run of a small configuration in a temporary directory."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
import yaml
from conftest import (
    REPO,
    SMALL_CONDITION,
    copy_workdir,
    make_workdir,
    shipped_config,
    snakemake,
)
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from stickslip.model import NOMINAL
from stickslip.report import format_cell

SCHEMA = REPO / "workflow" / "schemas" / "config.schema.yaml"

#: Lints accepted from `snakemake --lint`: the jobs run in the project's venv, on purpose.
ACCEPTED_LINTS = {"Specify a conda environment or container for each rule."}


# -- the shipped workflow ----------------------------------------------------------------------
def test_dry_run_of_shipped_config_is_clean():
    result = snakemake("-n", "--quiet", "rules", cwd=REPO)
    assert result.returncode == 0, result.stdout
    for bad in ("Error", "Exception", "Warning", "No validator found"):
        assert bad not in result.stdout, result.stdout


def test_lint_finds_nothing_but_the_accepted():
    result = snakemake("--lint", cwd=REPO)
    titles = set(re.findall(r"^\s+\* (.+?):?$", result.stdout, flags=re.MULTILINE))
    assert "Lints for" in result.stdout or result.returncode == 0, result.stdout
    assert titles <= ACCEPTED_LINTS, result.stdout


# -- the config schema -------------------------------------------------------------------------
def test_schema_is_self_contained_draft_2020_12():
    schema = yaml.safe_load(SCHEMA.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    refs = re.findall(r"\$ref['\"]?:\s*['\"]?([^'\"\s}]+)", SCHEMA.read_text())
    assert refs and all(ref.startswith("#/") for ref in refs)


def test_shipped_config_is_valid_and_defaults_are_filled():
    config = shipped_config()
    validate(config, str(SCHEMA))
    partial = shipped_config()
    del partial["report"]
    validate(partial, str(SCHEMA))
    assert partial["report"] == {
        "title": "Friction-induced limit cycling in a drill-string set-up",
        "friction_omega_max": 4.0,
    }


def _with(path: str, value, delete: bool = False) -> dict:
    config = shipped_config()
    *parents, last = path.split(".")
    node = config
    for key in parents:
        node = node[key]
    if delete:
        del node[last]
    else:
        node[last] = value
    return config


@pytest.mark.parametrize(
    ("config", "message"),
    [
        (_with("colour", "blue"), "'colour' was unexpected"),
        (_with("amplifier.u_min", "ten"), "'ten' is not of type 'number'"),
        (_with("amplifier.u_max", None, delete=True), "'u_max' is a required property"),
        (_with("report.friction_omega_max", -1.0), "-1.0 is less than or equal to the minimum"),
        (_with("parameter_sets", {}), "should be non-empty"),
        (_with("parameter_sets.bad/name", "nominal"), "does not match"),
        (_with("parameter_sets.fast", {"base": "nominal", "T_s": 0.2}), "T_s"),
        (_with("parameter_sets.fast", {"base": "nominal", "T_sl": "high"}), "high"),
        (_with("parameter_sets.partial", {"T_sl": 0.2}), "partial"),
        (_with("data", {"raw": 3}), "3 is not of type 'string'"),
    ],
)
def test_invalid_configs_are_rejected(config, message):
    with pytest.raises(WorkflowError) as info:
        validate(config, str(SCHEMA))
    assert message in str(info.value) or message in str(info.value.args), info.value.args


def test_invalid_config_stops_snakemake_with_the_key(tmp_path):
    config = _with("amplifier.u_mni", -5.0)
    result = snakemake("-n", cwd=make_workdir(tmp_path / "schema", config))
    assert result.returncode != 0
    assert "u_mni" in result.stdout and "unexpected" in result.stdout, result.stdout


def test_config_checks_beyond_the_schema(tmp_path):
    # common.smk calls stickslip.config.check_config (its rules: tests/test_faults.py), which
    # lists every problem at once
    config = _with("amplifier.u_min", 10.0)
    config["continuation"]["u_min"] = 7.0
    result = snakemake("-n", cwd=make_workdir(tmp_path / "amp", config))
    assert result.returncode != 0
    assert "config: amplifier.u_min (10 V) must be below amplifier.u_max" in result.stdout
    assert "config: continuation.u_min (7 V) must be below continuation.u_max" in result.stdout

    config = _with("parameter_sets.odd", {"base": "nominal", "dT_su": 1.0})
    result = snakemake("-n", cwd=make_workdir(tmp_path / "set", config))
    assert result.returncode != 0
    assert "parameter_sets.odd" in result.stdout and "dT_su" in result.stdout, result.stdout

    config = _with("parameter_sets.lost", "config/lost.yaml")
    result = snakemake("-n", cwd=make_workdir(tmp_path / "file", config))
    assert result.returncode != 0
    assert "parameter_sets.lost: parameter file 'config/lost.yaml' not found" in result.stdout


# -- end to end --------------------------------------------------------------------------------
@pytest.mark.slow
def test_end_to_end_small_config(e2e_run, tmp_path):
    # The run itself is the session fixture (tests/conftest.py); this test changes the config,
    # so it works on a copy.
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    config = copy.deepcopy(e2e_run.config)

    html = (workdir / "reports" / "report.html").read_text(encoding="utf-8")
    assert "<title>End-to-end test</title>" in html
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(images) >= 3 and all(len(image) > 1000 for image in images)
    for name in config["parameter_sets"]:
        assert f'alt="friction models, {name}"' in html
    for title in ("Measured data", "Identified models", "Experimental bifurcation diagrams",
                  "Bifurcation analysis"):
        assert f">{title}</h2>" in html, title
    assert not re.search(r'(?:src|href)="(?!#|data:)', html)  # self-contained
    for name in config["parameter_sets"]:
        assert f"Parameter set: {name}" in html
        data = json.loads((workdir / "results/model" / name / "thresholds.json").read_text())
        assert data["parameters_with_units"]["name"] == name
        for key, entry in data.items():
            if isinstance(entry, dict) and isinstance(entry.get("value"), float):
                assert f'<td class="nowrap">{format_cell(entry["value"])}</td>' in html, key
        assert (workdir / "results/model" / name / "friction.png").stat().st_size > 10_000
        assert (workdir / "logs/model" / name / "compute_thresholds.log").exists()

    nominal = json.loads((workdir / "results/model/nominal/thresholds.json").read_text())
    assert nominal["u_E"]["unit"] == "V"
    assert nominal["parameters_with_units"]["parameters"]["T_sl"] == {
        "value": NOMINAL.T_sl,
        "unit": "N m",
        "description": "static friction level, lower disc",
    }
    weak = json.loads((workdir / "results/model/weak_stribeck/parameters.json").read_text())
    assert weak["parameters"]["T_sl"]["value"] == 0.15

    # Nothing left to do; then a changed spec reruns that set only, an edited file its set only.
    assert "Nothing to be done" in snakemake("-n", cwd=workdir).stdout
    config["parameter_sets"]["weak_stribeck"]["T_sl"] = 0.16
    (workdir / "config" / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    assert rerun_sets(workdir) == {"weak_stribeck"}
    snakemake("--cores", "2", cwd=workdir)
    NOMINAL.replace(b_l=0.06).to_yaml(workdir / "params" / "from_file.yaml")
    assert rerun_sets(workdir) == {"from_file"}


def rerun_sets(workdir: Path) -> set[str]:
    """The parameter sets whose thresholds a dry run would recompute."""
    dry = snakemake("-n", cwd=workdir).stdout
    return set(re.findall(r"output: results/model/([^/]+)/thresholds\.json", dry))


# -- invalid conditions ------------------------------------------------------------------------
def _broken_copy(workdir: Path) -> Path:
    """A copy of the small condition whose manifest lists a file that is not there."""
    import shutil

    broken = workdir / "data" / "raw" / "broken"
    shutil.copytree(REPO / "data" / "raw" / SMALL_CONDITION, broken)
    (broken / "condition.yaml").write_text(
        (broken / "condition.yaml").read_text().replace(SMALL_CONDITION, "broken"))
    (broken / "ss_01_rest.csv.gz").unlink()
    return broken


def test_on_invalid_fail_stops_the_run_with_the_loader_message(tmp_path):
    config = shipped_config()
    config["data"]["on_invalid"] = "fail"
    workdir = make_workdir(tmp_path / "run", config, conditions=())
    _broken_copy(workdir)
    result = snakemake("--cores", "1", "results/conditions/broken/ingest.json", cwd=workdir)
    assert result.returncode != 0
    assert "ss_01_rest.csv.gz" in result.stdout and "does not follow the data format" in (
        result.stdout)
    assert not (workdir / "results/conditions/broken/ingest.json").exists()
