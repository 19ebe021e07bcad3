# Report stage: figures, the report sections and reports/report.html.
# A stage adds its section with a rule writing results/report/sections/<stage>.json and an entry
# in REPORT_SECTIONS (common.smk); see stickslip.report.


rule plot_friction:
    input:
        parameters="results/model/{parameter_set}/parameters.json",
        sources=package_sources("plotting"),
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
        sources=package_sources("report"),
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


rule render_report:
    input:
        sections=report_section_files(),
        sources=package_sources("report", templates=True),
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
        config=config_summary(),
    script:
        "../scripts/render_report.py"
