"""What the workflow tests share: running Snakemake in a test working directory, and one
end-to-end run of a small configuration, made once per session.

The run (``e2e_run``) is the slow part of the workflow tests (the joint identification); the
end-to-end test (tests/test_workflow.py), the rerun tests (tests/test_reruns.py) and the browser
test (tests/test_browser.py) all start from it. It is never modified: a test that changes
anything works on a copy (:func:`copy_workdir`), which keeps the files' times and Snakemake's
metadata, so the copy is as up to date as the original.

The helpers are imported by the test modules (``from conftest import ...``; pytest puts tests/
on the path).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from stickslip.model import NOMINAL

REPO = Path(__file__).resolve().parents[1]
SHIPPED_CONFIG = REPO / "config" / "config.yaml"

#: A small shipped condition, linked into test working directories as their data/raw.
SMALL_CONDITION = "F7.5N_25-30C"


def snakemake(*args: str, cwd: Path, timeout: float = 300, env: dict[str, str] | None = None
              ) -> subprocess.CompletedProcess:
    """Run the venv's Snakemake in ``cwd`` (with ``env`` added to the environment); stdout
    and stderr together in ``.stdout``."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=timeout,
        env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})},
    )


def make_workdir(path: Path, config: dict, conditions: tuple[str, ...] = (SMALL_CONDITION,)
                 ) -> Path:
    """A working directory with the repository's workflow (symlinked), ``config``, and a
    ``data/raw`` holding links to the shipped ``conditions``."""
    path.mkdir(parents=True, exist_ok=True)
    for name in ("Snakefile", "workflow", "profiles"):
        (path / name).symlink_to(REPO / name)
    raw = path / "data" / "raw"
    raw.mkdir(parents=True)
    for name in conditions:
        (raw / name).symlink_to(REPO / "data" / "raw" / name)
    (path / "config").mkdir()
    (path / "config" / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def shipped_config() -> dict:
    return yaml.safe_load(SHIPPED_CONFIG.read_text())


def copy_workdir(source: Path, target: Path) -> Path:
    """A copy of a working directory that Snakemake sees as equally up to date: links stay
    links (the workflow, the shipped conditions), files keep their modification times
    (``shutil.copy2``), and ``.snakemake/`` (its record of params, code and inputs) comes
    along."""
    shutil.copytree(source, target, symlinks=True, copy_function=shutil.copy2)
    return target


# -- dry runs ----------------------------------------------------------------------------------
_JOB_HEADER = re.compile(r"^(?:local)?(?:rule|checkpoint) (\S+):$")
_WILDCARDS = re.compile(r"^\s+wildcards: (.+)$")
_REASON = re.compile(r"^\s+reason: (.+)$")


def parse_jobs(output: str) -> dict[str, str]:
    """The jobs listed by ``snakemake -n`` (without the target ``all``): ``rule`` or
    ``rule[wildcard=value, ...]`` -> the reason Snakemake gives for running it."""
    jobs: dict[str, str] = {}
    name = None
    for line in output.splitlines():
        if m := _JOB_HEADER.match(line):
            name = m.group(1)
            jobs[name] = ""
        elif name is not None and (m := _WILDCARDS.match(line)):
            reason = jobs.pop(name)
            name = f"{name}[{m.group(1)}]"
            jobs[name] = reason
        elif name is not None and (m := _REASON.match(line)):
            jobs[name] = m.group(1)
        elif not line.startswith(" "):
            name = None
    jobs.pop("all", None)
    return jobs


def dry_run(workdir: Path, *args: str, env: dict[str, str] | None = None) -> dict[str, str]:
    """Jobs a run would execute now (see :func:`parse_jobs`); fails on a Snakemake error."""
    result = snakemake("-n", *args, cwd=workdir, env=env)
    assert result.returncode == 0, result.stdout
    jobs = parse_jobs(result.stdout)
    if not jobs:
        assert "Nothing to be done" in result.stdout, result.stdout
    return jobs


# -- the end-to-end run ------------------------------------------------------------------------
@dataclass(frozen=True)
class Run:
    """A finished run: its working directory, config and Snakemake's output."""

    workdir: Path
    config: dict
    stdout: str


def e2e_config() -> dict:
    """The shipped config with three kinds of parameter set (built-in, overrides, file), a test
    title, and no friction variants (those are tested in tests/test_continuation.py)."""
    config = shipped_config()
    config["parameter_sets"] = {
        "nominal": "nominal",
        "weak_stribeck": {"base": "nominal", "T_sl": 0.15, "omega_sl": 2.0},
        "from_file": "params/from_file.yaml",
    }
    config["report"] = {**config.get("report", {}), "title": "End-to-end test",
                        "friction_omega_max": 3.0}
    config["continuation"]["friction_variants"] = {}
    # The before/after simulations are covered by tests/test_discrepancy.py; here the rule,
    # its figures and the report section run without them (saves ~2 min).
    config["discrepancy"] = {**config.get("discrepancy", {}), "simulate": False}
    return config


def run_e2e(workdir: Path) -> Run:
    """Make a working directory with :func:`e2e_config` and the small condition, and run the
    whole workflow in it."""
    config = e2e_config()
    make_workdir(workdir, config)
    (workdir / "params").mkdir()
    NOMINAL.replace(b_l=0.05).to_yaml(workdir / "params" / "from_file.yaml")
    result = snakemake("--cores", "2", cwd=workdir, timeout=900)
    if result.returncode != 0:
        pytest.fail(f"the end-to-end run failed:\n{result.stdout}")
    return Run(workdir, config, result.stdout)


@pytest.fixture(scope="session")
def e2e_run(tmp_path_factory) -> Run:
    """The workflow run once on :func:`e2e_config` (read only: copy it to change anything)."""
    return run_e2e(tmp_path_factory.mktemp("e2e") / "run")
