# Model stage: thresholds of Section 4.1 of the paper (eqs. 7, 10, 11, 16-18) per parameter set.

REPORT_SECTIONS.append("model")


rule compute_thresholds:
    input:
        parameter_file=parameter_file,
        sources=script_sources("compute_thresholds"),
    output:
        thresholds="results/model/{parameter_set}/thresholds.json",
        parameters="results/model/{parameter_set}/parameters.json",
    log:
        "logs/model/{parameter_set}/compute_thresholds.log",
    benchmark:
        "benchmarks/out/compute_thresholds/{parameter_set}.tsv"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        spec=parameter_spec,
    script:
        "../scripts/compute_thresholds.py"
