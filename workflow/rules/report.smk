# Report stage: figures, the report sections, the summary table with its history, and
# reports/report.html. A stage adds its section with a rule writing
# results/report/sections/<stage>.json and an entry in REPORT_SECTIONS (common.smk); see
# stickslip.report. This file is included after every stage's (the Snakefile's last include):
# it reads REPORT_SECTIONS, the rules defined so far and their benchmark files.

from stickslip.report.tracking import git_commit, software_versions

# The summary comes first in the report, the comparison and the provenance last.
REPORT_SECTIONS.insert(0, "summary")
REPORT_SECTIONS.extend(["comparison", "provenance"])

#: Whether the discrepancy stage ([discrepancy], rule diagnose_discrepancy) is in the workflow;
#: without it the summary shows its verdict as not computed.
DISCREPANCY = rules.has("diagnose_discrepancy")
#: Append-only history of results/summary.csv: a side file of summarise_conditions, on purpose
#: not an output (Snakemake deletes outputs before rerunning a job); see stickslip.report.tracking.
SUMMARY_HISTORY = "results/summary_history.csv"
#: The code that made the report: a params of the provenance and the report, so that a new
#: commit (or newly uncommitted changes) or new software re-renders them.
COMMIT = git_commit(Path(workflow.main_snakefile).resolve().parent)
SOFTWARE = software_versions()


rule plot_friction:
    input:
        parameters="results/model/{parameter_set}/parameters.json",
        sources=script_sources("plot_friction"),
    output:
        figure=report(
            "results/model/{parameter_set}/friction.png",
            caption="../report/friction.rst",
            category="Model",
            subcategory="Friction models",
            labels={"parameter set": "{parameter_set}", "figure": "friction models"},
        ),
    log:
        "logs/model/{parameter_set}/plot_friction.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        omega_max=report_option("friction_omega_max"),
    script:
        "../scripts/plot_friction.py"


rule build_model_section:
    input:
        thresholds=expand(
            "results/model/{parameter_set}/thresholds.json",
            parameter_set=PARAMETER_SETS,
        ),
        figures=expand(
            "results/model/{parameter_set}/friction.png", parameter_set=PARAMETER_SETS
        ),
        sources=script_sources("build_model_section"),
    output:
        section="results/report/sections/model.json",
    log:
        "logs/report/build_model_section.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        parameter_sets=PARAMETER_SETS,
    script:
        "../scripts/build_model_section.py"


rule summarise_conditions:
    input:
        records=valid_ingest_records,
        params=valid_condition_outputs("results/conditions/{condition}/params.json"),
        thresholds=valid_condition_outputs("results/conditions/{condition}/thresholds.json"),
        points=valid_condition_outputs("results/conditions/{condition}/points.json"),
        experiments=valid_condition_outputs("results/conditions/{condition}/experiment_summary.json"),
        discrepancy=(
            valid_condition_outputs("results/conditions/{condition}/discrepancy.json")
            if DISCREPANCY
            else []
        ),
        sources=script_sources("build_summary"),
    output:
        summary=report(
            "results/summary.csv",
            category="Summary",
            labels={"table": "summary of the conditions"},
        ),
    log:
        "logs/report/summarise_conditions.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        history=SUMMARY_HISTORY,
    script:
        "../scripts/build_summary.py"


rule build_summary_section:
    input:
        summary="results/summary.csv",
        discrepancy=(
            valid_condition_outputs("results/conditions/{condition}/discrepancy.json")
            if DISCREPANCY
            else []
        ),
        sources=script_sources("build_summary_section"),
    output:
        section="results/report/sections/summary.json",
    log:
        "logs/report/build_summary_section.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        history=SUMMARY_HISTORY,
    script:
        "../scripts/build_summary_section.py"


rule build_comparison_section:
    input:
        summary="results/summary.csv",
        params=valid_condition_outputs("results/conditions/{condition}/params.json"),
        points=valid_condition_outputs("results/conditions/{condition}/points.json"),
        tables=valid_condition_outputs("results/conditions/{condition}/continuation.csv"),
        experiments=valid_condition_outputs("results/conditions/{condition}/experiment.csv"),
        experiment_summaries=valid_condition_outputs(
            "results/conditions/{condition}/experiment_summary.json"
        ),
        samples=identification_samples,
        sources=script_sources("build_comparison_section"),
    output:
        section="results/report/sections/comparison.json",
        figure=report(
            "results/comparison/conditions.png",
            category="Comparison",
            labels={"figure": "friction and bifurcation diagrams of all conditions"},
        ),
    log:
        "logs/report/build_comparison_section.log",
    benchmark:
        "benchmarks/out/build_comparison_section.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/build_comparison_section.py"


# Rules with a benchmark file and their stage (the .smk file defining them), for the time per
# stage; the wildcard values that are current (a benchmark file of another value is stale).
BENCHMARKS = {r.name: str(r.benchmark) for r in workflow.rules if r.benchmark}
STAGES = {r.name: Path(r.snakefile).stem for r in workflow.rules}
BENCHMARK_WILDCARDS = {
    "condition": CONDITIONS,
    "parameter_set": PARAMETER_SETS,
    "variant": list(VARIANTS),
}


rule build_provenance_section:
    input:
        records=expand("results/conditions/{condition}/ingest.json", condition=CONDITIONS),
        files=[f for name in CONDITIONS for f in files_of_condition(name)],
        # Every other section: this one is made last, when every benchmark file is written.
        sections=[
            f
            for f in report_section_files()
            if f != "results/report/sections/provenance.json"
        ],
        sources=script_sources("build_provenance_section"),
    output:
        section="results/report/sections/provenance.json",
    log:
        "logs/report/build_provenance_section.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        config=config_summary(),
        commit=COMMIT,
        software=SOFTWARE,
        benchmarks=BENCHMARKS,
        stages=STAGES,
        known=BENCHMARK_WILDCARDS,
    script:
        "../scripts/build_provenance_section.py"


rule render_report:
    input:
        sections=report_section_files(),
        sources=script_sources("render_report", templates=True),
    output:
        html="reports/report.html",
    log:
        "logs/report/render_report.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        title=report_option("title"),
        commit=COMMIT,
    script:
        "../scripts/render_report.py"
