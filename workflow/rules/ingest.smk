# Ingest stage: validate each condition's logs (stickslip.logs) before anything is computed.
# An invalid condition is reported (or stops the run, data.on_invalid: fail); its earlier
# results are deleted and no later stage runs for it.

REPORT_SECTIONS.append("data")


checkpoint ingest_condition:
    input:
        files=condition_files,
        sources=script_sources("ingest_condition"),
    output:
        record="results/conditions/{condition}/ingest.json",
    log:
        "logs/conditions/{condition}/ingest_condition.log",
    benchmark:
        "benchmarks/out/ingest_condition/{condition}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        folder=condition_folder,
        settings=loader_settings(),
        on_invalid=config["data"]["on_invalid"],
    script:
        "../scripts/ingest_condition.py"


rule build_data_section:
    input:
        records=expand("results/conditions/{condition}/ingest.json", condition=CONDITIONS),
        sources=script_sources("build_data_section"),
    output:
        section="results/report/sections/data.json",
    log:
        "logs/report/build_data_section.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        raw=str(RAW),
    script:
        "../scripts/build_data_section.py"
