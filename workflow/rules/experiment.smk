# Experiment stage ([experiment]): the experimental bifurcation diagram from the steady-state
# logs (the paper's Section 5.1 procedure), its figures drawn from the result files, its section.

REPORT_SECTIONS.append("experiment")


rule analyse_steady_states:
    input:
        record="results/conditions/{condition}/ingest.json",
        files=condition_files,
        sources=script_sources("analyse_steady_states"),
    output:
        table="results/conditions/{condition}/experiment.csv",
        summary="results/conditions/{condition}/experiment_summary.json",
        timeseries="results/conditions/{condition}/experiment_timeseries.csv",
    log:
        "logs/conditions/{condition}/analyse_steady_states.log",
    benchmark:
        "benchmarks/out/analyse_steady_states/{condition}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        folder=condition_folder,
        loader=loader_settings(),
        settings=config["experiment"],
    script:
        "../scripts/analyse_steady_states.py"


rule plot_experiment:
    input:
        table="results/conditions/{condition}/experiment.csv",
        summary="results/conditions/{condition}/experiment_summary.json",
        timeseries="results/conditions/{condition}/experiment_timeseries.csv",
        sources=script_sources("plot_experiment"),
    output:
        diagram=report(
            "results/conditions/{condition}/figures/experiment_diagram.png",
            caption="../report/experiment_diagram.rst",
            category="Experiment",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "bifurcation diagram"},
        ),
        period=report(
            "results/conditions/{condition}/figures/experiment_period.png",
            caption="../report/experiment_period.rst",
            category="Experiment",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "period"},
        ),
        timeseries=report(
            "results/conditions/{condition}/figures/experiment_timeseries.png",
            caption="../report/experiment_timeseries.rst",
            category="Experiment",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "time series"},
        ),
    log:
        "logs/conditions/{condition}/plot_experiment.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/plot_experiment.py"


rule build_experiment_section:
    input:
        tables=valid_condition_outputs("results/conditions/{condition}/experiment.csv"),
        summaries=valid_condition_outputs("results/conditions/{condition}/experiment_summary.json"),
        diagrams=valid_condition_outputs("results/conditions/{condition}/figures/experiment_diagram.png"),
        periods=valid_condition_outputs("results/conditions/{condition}/figures/experiment_period.png"),
        timeseries=valid_condition_outputs(
            "results/conditions/{condition}/figures/experiment_timeseries.png"
        ),
        sources=script_sources("build_experiment_section"),
    output:
        section="results/report/sections/experiment.json",
    log:
        "logs/report/build_experiment_section.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/build_experiment_section.py"
