# Discrepancy stage ([discrepancy]): what the identified model gets wrong, per condition; the
# named cause's extension and its gain (stickslip.discrepancy); its figures drawn from the
# result files (stickslip.report.discrepancy), its section.

REPORT_SECTIONS.append("discrepancy")


rule diagnose_discrepancy:
    input:
        record="results/conditions/{condition}/ingest.json",
        files=condition_files,
        model="results/conditions/{condition}/params.json",
        experiment="results/conditions/{condition}/experiment.csv",
        experiment_summary="results/conditions/{condition}/experiment_summary.json",
        points="results/conditions/{condition}/points.json",
        sources=script_sources("diagnose_discrepancy"),
    output:
        document="results/conditions/{condition}/discrepancy.json",
        extended="results/conditions/{condition}/extended/continuation.csv",
        evidence="results/conditions/{condition}/discrepancy_evidence.csv",
        timeseries="results/conditions/{condition}/discrepancy_timeseries.csv",
    log:
        "logs/conditions/{condition}/diagnose_discrepancy.log",
    benchmark:
        "benchmarks/out/diagnose_discrepancy/{condition}.tsv"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        folder=condition_folder,
        loader=loader_settings(),
        settings=config["discrepancy"],
    script:
        "../scripts/diagnose_discrepancy.py"


rule plot_discrepancy:
    input:
        document="results/conditions/{condition}/discrepancy.json",
        extended="results/conditions/{condition}/extended/continuation.csv",
        evidence="results/conditions/{condition}/discrepancy_evidence.csv",
        timeseries="results/conditions/{condition}/discrepancy_timeseries.csv",
        experiment="results/conditions/{condition}/experiment.csv",
        points="results/conditions/{condition}/points.json",
        continuation="results/conditions/{condition}/continuation.csv",
        sources=script_sources("plot_discrepancy"),
    output:
        evidence=report(
            "results/conditions/{condition}/figures/discrepancy_evidence.png",
            category="Discrepancy",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "evidence"},
        ),
        diagram=report(
            "results/conditions/{condition}/figures/discrepancy_diagram.png",
            category="Discrepancy",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "before and after"},
        ),
        timeseries=report(
            "results/conditions/{condition}/figures/discrepancy_timeseries.png",
            category="Discrepancy",
            subcategory="{condition}",
            labels={"condition": "{condition}", "figure": "time series"},
        ),
    log:
        "logs/conditions/{condition}/plot_discrepancy.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/plot_discrepancy.py"


rule pool_shared_parameters:
    input:
        documents=valid_condition_outputs("results/conditions/{condition}/discrepancy.json"),
        sources=script_sources("pool_shared_parameters"),
    output:
        shared="results/comparison/shared_parameters.json",
    log:
        "logs/comparison/pool_shared_parameters.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/pool_shared_parameters.py"


rule build_discrepancy_section:
    input:
        documents=valid_condition_outputs("results/conditions/{condition}/discrepancy.json"),
        shared="results/comparison/shared_parameters.json",
        evidence=valid_condition_outputs("results/conditions/{condition}/figures/discrepancy_evidence.png"),
        diagrams=valid_condition_outputs("results/conditions/{condition}/figures/discrepancy_diagram.png"),
        timeseries=valid_condition_outputs(
            "results/conditions/{condition}/figures/discrepancy_timeseries.png"
        ),
        sources=script_sources("build_discrepancy_section"),
    output:
        section="results/report/sections/discrepancy.json",
    log:
        "logs/report/build_discrepancy_section.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/build_discrepancy_section.py"
