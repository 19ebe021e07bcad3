# Identification stage ([identification]): friction and mechanical parameters per condition,
# shared parameters jointly over all valid conditions (stickslip.identify).

REPORT_SECTIONS.append("identification")

#: The joint identification's log: a condition that could not be identified points to it.
IDENTIFY_LOG = "logs/identification/identify_models.log"


rule identify_models:
    input:
        records=valid_ingest_records,
        files=valid_condition_files,
        sources=script_sources("identify_models"),
    output:
        joint="results/identification/joint.json",
        samples="results/identification/friction_samples.csv",
    log:
        IDENTIFY_LOG,
    benchmark:
        "benchmarks/out/identify_models.tsv"
    threads: config["threads"]
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        folders=valid_condition_folders,
        loader=loader_settings(),
        settings=config["identification"],
    script:
        "../scripts/identify_models.py"


rule write_identified_model:
    input:
        joint="results/identification/joint.json",
        samples="results/identification/friction_samples.csv",
        sources=script_sources("write_identified_model"),
    output:
        params="results/conditions/{condition}/params.json",
        friction_fit="results/conditions/{condition}/friction_fit.csv",
        thresholds="results/conditions/{condition}/thresholds.json",
    log:
        "logs/conditions/{condition}/write_identified_model.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        identify_log=IDENTIFY_LOG,
    script:
        "../scripts/write_identified_model.py"


rule plot_friction_fit:
    input:
        params="results/conditions/{condition}/params.json",
        friction_fit="results/conditions/{condition}/friction_fit.csv",
        sources=script_sources("plot_friction_fit"),
    output:
        figure="results/conditions/{condition}/figures/friction_fit.png",
    log:
        "logs/conditions/{condition}/plot_friction_fit.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/plot_friction_fit.py"


rule build_identification_section:
    input:
        params=valid_condition_outputs("results/conditions/{condition}/params.json"),
        figures=valid_condition_outputs("results/conditions/{condition}/figures/friction_fit.png"),
        sources=script_sources("build_identification_section"),
    output:
        section="results/report/sections/identification.json",
    log:
        "logs/report/build_identification_section.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/build_identification_section.py"
