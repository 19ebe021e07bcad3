"""Reproducible reruns: what Snakemake recomputes after a change, and only that.

Every test starts from a copy of the session's end-to-end run (tests/conftest.py: the small
condition F7.5N_25-30C, three parameter sets), changes one thing and asks a dry run
(``snakemake -n``) which jobs would run; only (d) runs the whole workflow a second time.

What reruns is stated per rule in the classes below. The one non-obvious entry: the
identification is **joint** (``identification.shared``: the upper disc, the string and the
inertias are estimated over all conditions at once, in the single job ``identify_models``), so
new or edited data of one condition changes every condition's identified model, and the jobs
downstream of it (``write_identified_model``, ``continue_orbits_condition``,
``diagnose_discrepancy`` and their figures) rerun for every condition. A condition's own data
jobs (ingest, steady-state analysis) and everything that depends on parameter sets only never
rerun for another condition's data.

A new rule must be put in one of the classes (``test_every_rule_is_classified``). A figure rule
reruns with the files it draws: a parameter set's figures are in the class of the rule that
writes them (``plot_bifurcation`` with ``continue_orbits``), a condition's in
:data:`FIGURE_RULES` with the rule they draw from (:data:`DRAWN_FROM`). A change of a figure's
style reruns figures, sections and the report only (:data:`DRAWING_RULES`, test (f)).
"""

from __future__ import annotations

import csv
import gzip
import json
import shutil
from pathlib import Path

import pytest
from conftest import (
    REPO,
    SMALL_CONDITION,
    copy_workdir,
    dry_run,
    make_workdir,
    parse_jobs,
    run_e2e,
    shipped_config,
    snakemake,
)

from stickslip.report import without_run_dependent

#: The condition added to the run (another shipped one).
NEW_CONDITION = "F12.2N_25-30C"

#: Per condition, on the condition's own data only: rerun for a change of that condition.
DATA_RULES = {"ingest_condition", "analyse_steady_states"}
#: One job over all valid conditions (the joint identification): reruns for any data change.
JOINT_RULES = {"identify_models"}
#: Per condition, downstream of the joint identification: rerun for every condition whenever
#: the identification does.
IDENTIFIED_RULES = {"write_identified_model", "continue_orbits_condition",
                    "diagnose_discrepancy"}
#: The summary table, the shared parameters pooled across conditions, the report's sections
#: that take every condition's results (and the provenance, which takes every input file and
#: section), and the report.
REPORT_RULES = {
    "pool_shared_parameters",
    "build_data_section",
    "build_experiment_section",
    "build_identification_section",
    "build_continuation_section",
    "build_discrepancy_section",
    "summarise_conditions",
    "build_summary_section",
    "build_comparison_section",
    "build_provenance_section",
    "render_report",
}
#: Depend on the configured parameter sets only, never on data/raw.
PARAMETER_SET_RULES = {
    "compute_thresholds",
    "plot_friction",
    "continue_orbits",
    "continue_variant",
    "plot_bifurcation",
    "plot_variant_bifurcation",
    "build_model_section",
}
#: Per condition, figures drawn from finished results (stickslip.report): rerun exactly when
#: the job whose results they draw does (:data:`DRAWN_FROM`), never for a change of the science
#: alone.
FIGURE_RULES = {"plot_experiment", "plot_friction_fit", "plot_condition_bifurcation",
                "plot_discrepancy"}
DRAWN_FROM = {"plot_experiment": "analyse_steady_states",
              "plot_friction_fit": "write_identified_model",
              "plot_condition_bifurcation": "continue_orbits_condition",
              "plot_discrepancy": "diagnose_discrepancy"}
#: Every rule that draws a figure: with the sections and the report, the only rules a change of
#: the figures' style (``stickslip.report.style``) may rerun.
DRAWING_RULES = FIGURE_RULES | {"plot_friction", "plot_bifurcation", "plot_variant_bifurcation"}
#: A class may name a rule of a stage not (yet) in the workflow; only the workflow's rules count.
CLASSES = (DATA_RULES, JOINT_RULES, IDENTIFIED_RULES, REPORT_RULES, PARAMETER_SET_RULES,
           FIGURE_RULES)


@pytest.fixture(scope="module")
def workflow_rules(e2e_run) -> set[str]:
    """The rules of the workflow (``snakemake --list-rules``), without ``all``."""
    result = snakemake("--list-rules", cwd=e2e_run.workdir)
    assert result.returncode == 0, result.stdout
    lines = [line.strip() for line in result.stdout.splitlines()]
    return {line for line in lines if line and " " not in line} - {"all"}


def job(rule: str, condition: str | None = None) -> str:
    """A job's name as :func:`conftest.parse_jobs` gives it."""
    return f"{rule}[condition={condition}]" if condition else rule


def expected_after_data_change(changed: set[str], conditions: set[str], rules: set[str]
                               ) -> set[str]:
    """The jobs of the workflow's ``rules`` that must run when the data of the conditions
    ``changed`` (new or edited) are different and the workflow holds ``conditions``."""
    jobs = (
        {job(rule, c) for rule in DATA_RULES & rules for c in changed}
        | (JOINT_RULES & rules)
        | {job(rule, c) for rule in IDENTIFIED_RULES & rules for c in conditions}
        | (REPORT_RULES & rules)
    )
    return jobs | {job(rule, c) for rule in FIGURE_RULES & rules for c in conditions
                   if job(DRAWN_FROM[rule], c) in jobs}


def assert_jobs(jobs: dict[str, str], expected: set[str]) -> None:
    """``jobs`` (from a dry run) are exactly ``expected``; the message lists Snakemake's
    reasons (an edit of the package's sources while the tests run shows up here)."""
    unexpected = {name: jobs[name] for name in sorted(set(jobs) - expected)}
    missing = sorted(expected - set(jobs))
    assert not unexpected and not missing, (
        f"unexpected jobs (with Snakemake's reason): {json.dumps(unexpected, indent=1)}\n"
        f"missing jobs: {missing}"
    )


def assert_plan_after_data_change(workdir: Path, changed: str, other: str, rules: set[str]
                                  ) -> None:
    """The jobs planned after the data of the condition ``changed`` changed (beside the
    condition ``other``) are :func:`expected_after_data_change`.

    The changed condition's ingest checkpoint runs first: until it has, Snakemake cannot plan
    the jobs after it (which conditions are valid), and the dry run lists only what it knows,
    which must already leave out the other condition.
    """
    first = dry_run(workdir)
    assert job("ingest_condition", changed) in first, first
    assert not any(f"condition={other}]" in name for name in first), first
    assert run_targets(workdir, f"results/conditions/{changed}/ingest.json") == {
        job("ingest_condition", changed)
    }
    assert_jobs(
        dry_run(workdir),
        expected_after_data_change({changed}, {changed, other}, rules)
        - {job("ingest_condition", changed)},
    )


def add_condition(workdir: Path, name: str = NEW_CONDITION, raw: str = "data/raw") -> None:
    folder = workdir / raw / name
    folder.parent.mkdir(parents=True, exist_ok=True)
    folder.symlink_to(REPO / "data" / "raw" / name)


def run_targets(workdir: Path, *targets: str) -> set[str]:
    """Run (for real) what ``targets`` need; the names of the jobs that ran."""
    result = snakemake("--cores", "2", *targets, cwd=workdir)
    assert result.returncode == 0, result.stdout
    return set(parse_jobs(result.stdout))


def output_times(workdir: Path) -> dict[str, int]:
    return {
        str(p.relative_to(workdir)): p.stat().st_mtime_ns
        for top in ("results", "reports")
        for p in (workdir / top).rglob("*")
        if p.is_file()
    }


# -- the rule classes cover the workflow --------------------------------------------------------
def test_every_rule_is_classified(workflow_rules):
    assert "render_report" in workflow_rules, workflow_rules
    classified = set().union(*CLASSES)
    assert workflow_rules <= classified, (
        f"rules {sorted(workflow_rules - classified)} are in no class of tests/test_reruns.py: "
        "say there what reruns them"
    )
    for i, first in enumerate(CLASSES):
        for second in CLASSES[i + 1:]:
            assert not first & second, first & second


# -- (a) nothing changed ----------------------------------------------------------------------
@pytest.mark.slow
def test_rerun_with_nothing_changed_runs_no_job(e2e_run, tmp_path):
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    assert dry_run(workdir) == {}
    before = output_times(workdir)
    assert run_targets(workdir) == set()
    assert output_times(workdir) == before  # no output rewritten


# -- (b) a new condition --------------------------------------------------------------------------
@pytest.mark.slow
def test_new_condition_runs_its_jobs_the_joint_identification_and_the_report(
    e2e_run, workflow_rules, tmp_path
):
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    add_condition(workdir)
    assert_plan_after_data_change(workdir, NEW_CONDITION, SMALL_CONDITION, workflow_rules)


# -- (c) an edited run file -----------------------------------------------------------------------
@pytest.mark.slow
def test_edited_run_file_reruns_only_what_depends_on_it(e2e_run, workflow_rules, tmp_path):
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    # The condition as a real folder (the link points into the repository): same files, same
    # times, so still nothing to do.
    folder = workdir / "data" / "raw" / SMALL_CONDITION
    folder.unlink()
    shutil.copytree(REPO / "data" / "raw" / SMALL_CONDITION, folder, copy_function=shutil.copy2)
    assert dry_run(workdir) == {}
    # A second condition whose own data jobs (and their figures) are done: they must not rerun
    # for the edit.
    add_condition(workdir)
    figure = f"results/conditions/{NEW_CONDITION}/figures/experiment_diagram.png"
    assert run_targets(workdir, figure) == {
        job(rule, NEW_CONDITION) for rule in DATA_RULES | {"plot_experiment"}
    }

    # The edit: the last sample of one steady-state run dropped.
    run_file = folder / "ss_01_rest.csv.gz"
    lines = gzip.decompress(run_file.read_bytes()).decode().splitlines(keepends=True)
    run_file.write_bytes(gzip.compress("".join(lines[:-1]).encode(), mtime=0))

    # The edited condition's jobs, the joint identification and what follows from it for both
    # conditions (the new condition's identified-model jobs have not run yet anyway), the
    # report; not the other condition's data jobs, not the parameter sets' jobs.
    assert_plan_after_data_change(workdir, SMALL_CONDITION, NEW_CONDITION, workflow_rules)


# -- (e) another data folder from the command line ------------------------------------------------
@pytest.mark.slow
def test_config_raw_points_the_workflow_at_another_folder(e2e_run, tmp_path):
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    config_file = (workdir / "config" / "config.yaml").read_bytes()
    add_condition(workdir, raw="elsewhere/raw")
    jobs = dry_run(workdir, "--config", "raw=elsewhere/raw")
    assert job("ingest_condition", NEW_CONDITION) in jobs
    assert not any(SMALL_CONDITION in name for name in jobs), jobs
    # The data really come from there, and nothing was edited to get it.
    run_targets(workdir, f"results/conditions/{NEW_CONDITION}/ingest.json", "--config",
                "raw=elsewhere/raw")
    record = json.loads(
        (workdir / "results" / "conditions" / NEW_CONDITION / "ingest.json").read_text())
    assert record["valid"] and record["folder"] == f"elsewhere/raw/{NEW_CONDITION}"
    assert (workdir / "config" / "config.yaml").read_bytes() == config_file
    # Without the override the workflow is back on data/raw, where nothing changed.
    assert dry_run(workdir) == {}


def test_config_raw_that_does_not_exist_stops_with_the_folder(tmp_path):
    workdir = make_workdir(tmp_path / "run", shipped_config())
    result = snakemake("-n", "--config", "raw=no/such/folder", cwd=workdir)
    assert result.returncode != 0
    assert "raw data folder 'no/such/folder' does not exist" in result.stdout, result.stdout


# -- (d) identical inputs, identical results ------------------------------------------------------
#: Wall-clock times stored in results (when a computation ran: provenance, not a result):
#: file name -> CSV columns. Every other byte of every result file must agree between two runs.
WALL_CLOCK_COLUMNS = {"summary_history.csv": ["recorded_at"]}


def _without_wall_clock(path: Path) -> list[list[str]]:
    rows = list(csv.reader(path.read_text().splitlines()))
    drop = [rows[0].index(column) for column in WALL_CLOCK_COLUMNS[path.name]]
    return [[v for i, v in enumerate(row) if i not in drop] for row in rows]


@pytest.fixture(scope="module")
def second_run(tmp_path_factory):
    """The end-to-end run again, on the same inputs, in another directory."""
    return run_e2e(tmp_path_factory.mktemp("second") / "run")


def result_files(results: Path) -> list[str]:
    """A run's results (JSON, CSV, PNG) relative to ``results/``, without the report's
    intermediate files under ``results/report/`` (compared with the report, below)."""
    return sorted(
        str(p.relative_to(results))
        for pattern in ("*.json", "*.csv", "*.png")
        for p in results.rglob(pattern)
        if p.relative_to(results).parts[0] != "report"
    )


@pytest.mark.slow
def test_identical_inputs_give_identical_results(e2e_run, second_run):
    first, second = e2e_run.workdir / "results", second_run.workdir / "results"
    files = result_files(first)
    assert len(files) > 20 and any(name.endswith("params.json") for name in files)
    assert files == result_files(second)
    differ = [name for name in files if (first / name).read_bytes() != (second / name).read_bytes()]
    unexplained = [
        name
        for name in differ
        if Path(name).name not in WALL_CLOCK_COLUMNS
        or _without_wall_clock(first / name) != _without_wall_clock(second / name)
    ]
    assert not unexplained, f"results differ between two runs on the same inputs: {unexplained}"


def _comparable(path: Path) -> object:
    """A report file without its run-dependent blocks (stickslip.report.run_dependent: the
    measured times); a section (JSON) with that done to each of its HTML strings."""

    def strip(node):
        if isinstance(node, str):
            return without_run_dependent(node)
        if isinstance(node, list):
            return [strip(item) for item in node]
        if isinstance(node, dict):
            return {key: strip(value) for key, value in node.items()}
        return node

    text = path.read_text(encoding="utf-8")
    return strip(json.loads(text)) if path.suffix == ".json" else without_run_dependent(text)


@pytest.mark.slow
def test_identical_inputs_give_an_identical_report(e2e_run, second_run):
    """The report and its sections, but for the blocks marked run-dependent."""
    names = ["reports/report.html"] + sorted(
        str(p.relative_to(e2e_run.workdir))
        for p in (e2e_run.workdir / "results" / "report").rglob("*")
        if p.is_file()
    )
    assert any(name.endswith("sections/provenance.json") for name in names), names
    differ = [
        name
        for name in names
        if _comparable(e2e_run.workdir / name) != _comparable(second_run.workdir / name)
    ]
    assert not differ, f"report files that differ between two runs on the same inputs: {differ}"


# -- progress in the logs -------------------------------------------------------------------------
def test_long_jobs_log_their_progress_to_the_rule_log(e2e_run):
    logs = e2e_run.workdir / "logs"
    identify = (logs / "identification" / "identify_models.log").read_text()
    # Lines "<time> stickslip.<module> INFO: <message>": the stages, every Levenberg-Marquardt
    # iteration, the outcome.
    for pattern in ("INFO: prepared ", "INFO: equation error: ", "INFO: output error: iteration 1,",
                    " iterations; standard errors"):
        assert pattern in identify, (pattern, identify)
    # Every branch started and ended, with its number of orbits, and the total.
    continuation = (logs / "model" / "nominal" / "continue_orbits.log").read_text()
    for pattern in ("INFO: branch from the Hopf point", " orbits, end: ", "map evaluations"):
        assert pattern in continuation, (pattern, continuation)


# -- (f) a figure's style changed ----------------------------------------------------------------
@pytest.mark.slow
def test_style_change_reruns_only_figures_sections_and_the_report(e2e_run, tmp_path):
    """The science never draws: an edit of ``stickslip.report.style`` (on a copy of the
    package, imported through ``PYTHONPATH``) reruns every figure, the sections and the report,
    and no job that computes (every drawing rule the run had: it has no friction variants).
    Rerun trigger ``mtime`` only: the copy's sources are other paths,
    which the trigger ``input`` would count as a change of every job."""
    workdir = copy_workdir(e2e_run.workdir, tmp_path / "run")
    package = tmp_path / "src" / "stickslip"
    shutil.copytree(REPO / "src" / "stickslip", package, copy_function=shutil.copy2,
                    ignore=shutil.ignore_patterns("__pycache__"))
    (package / "report" / "style.py").touch()
    jobs = dry_run(workdir, "--rerun-triggers", "mtime",
                   env={"PYTHONPATH": str(package.parent)})
    rules = {name.split("[")[0] for name in jobs}
    # the model section is a section too, of the parameter sets' class
    allowed = DRAWING_RULES | REPORT_RULES | {"build_model_section"}
    assert rules <= allowed, {name: reason for name, reason in jobs.items()
                              if name.split("[")[0] not in allowed}
    drawn = DRAWING_RULES & {name.split("[")[0] for name in parse_jobs(e2e_run.stdout)}
    assert drawn, "the run drew no figure"
    assert drawn <= rules, sorted(drawn - rules)
    assert "render_report" in rules
