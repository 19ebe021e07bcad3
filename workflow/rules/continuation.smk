# Continuation stage ([continuation]): equilibria and periodic orbits followed in u_c. The
# continue_* rules write the diagrams (continuation.csv, points.json); the plot_*bifurcation
# rules draw them (bifurcation.png), so a change of a figure reruns no continuation.
REPORT_SECTIONS.append("continuation")

from stickslip.continuation import LOWER_FRICTION_KEYS, NOT_SETTINGS
from stickslip.workflow import friction_variant_groups, friction_variant_jobs

# The config block (defaults filled in by the schema); the settings of the continuation proper,
# the friction variants of Section 4.3 (name -> group, base, overrides), their groups.
CONTINUATION = config["continuation"]
CONTINUATION_SETTINGS = {
    key: value for key, value in CONTINUATION.items() if key not in NOT_SETTINGS
}
VARIANTS = friction_variant_jobs(CONTINUATION, config["parameter_sets"], LOWER_FRICTION_KEYS)
VARIANT_GROUPS = friction_variant_groups(CONTINUATION)
#: The diagrams' figures that no report section embeds, made for `snakemake --report` (targets
#: of rule all): the friction variants' and, per valid condition, the identified model's.
CONTINUATION_FIGURES = [
    *expand("results/continuation/variants/{variant}/bifurcation.png", variant=list(VARIANTS)),
    valid_condition_outputs("results/conditions/{condition}/figures/bifurcation.png"),
]


wildcard_constraints:
    variant="|".join(re.escape(name) for name in VARIANTS) or "(?!)",


rule continue_orbits:
    input:
        parameter_file=parameter_file,
        sources=script_sources("continue_orbits"),
    output:
        table="results/model/{parameter_set}/continuation.csv",
        points="results/model/{parameter_set}/points.json",
    log:
        "logs/model/{parameter_set}/continue_orbits.log",
    benchmark:
        "benchmarks/out/continue_orbits/{parameter_set}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        spec=parameter_spec,
        overrides={},
        settings=CONTINUATION_SETTINGS,
    script:
        "../scripts/continue_orbits.py"


rule continue_variant:
    input:
        parameter_file=lookup(dpath="{variant}/base_files", within=VARIANTS),
        sources=script_sources("continue_orbits"),
    output:
        table="results/continuation/variants/{variant}/continuation.csv",
        points="results/continuation/variants/{variant}/points.json",
    log:
        "logs/continuation/variants/{variant}/continue_variant.log",
    benchmark:
        "benchmarks/out/continue_variant/{variant}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        spec=lookup(dpath="{variant}/base_spec", within=VARIANTS),
        overrides=lookup(dpath="{variant}/overrides", within=VARIANTS),
        settings=CONTINUATION_SETTINGS,
    script:
        "../scripts/continue_orbits.py"


rule continue_orbits_condition:
    input:
        model="results/conditions/{condition}/params.json",
        sources=script_sources("continue_orbits"),
    output:
        table="results/conditions/{condition}/continuation.csv",
        points="results/conditions/{condition}/points.json",
    log:
        "logs/conditions/{condition}/continue_orbits_condition.log",
    benchmark:
        "benchmarks/out/continue_orbits_condition/{condition}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=15,
    params:
        overrides={},
        settings=CONTINUATION_SETTINGS,
    script:
        "../scripts/continue_orbits.py"


# -- figures (cf. Fig. 9), from the diagrams' files ---------------------------------------------
rule plot_bifurcation:
    input:
        table="results/model/{parameter_set}/continuation.csv",
        points="results/model/{parameter_set}/points.json",
        sources=script_sources("plot_bifurcation"),
    output:
        figure=report(
            "results/model/{parameter_set}/bifurcation.png",
            category="Continuation",
            subcategory="Bifurcation diagrams",
            labels={"parameter set": "{parameter_set}", "figure": "bifurcation diagram"},
        ),
    log:
        "logs/model/{parameter_set}/plot_bifurcation.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/plot_bifurcation.py"


rule plot_variant_bifurcation:
    input:
        table="results/continuation/variants/{variant}/continuation.csv",
        points="results/continuation/variants/{variant}/points.json",
        sources=script_sources("plot_bifurcation"),
    output:
        figure=report(
            "results/continuation/variants/{variant}/bifurcation.png",
            category="Continuation",
            subcategory="Friction variants",
            labels={"variant": "{variant}", "figure": "bifurcation diagram"},
        ),
    log:
        "logs/continuation/variants/{variant}/plot_variant_bifurcation.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/plot_bifurcation.py"


rule plot_condition_bifurcation:
    input:
        table="results/conditions/{condition}/continuation.csv",
        points="results/conditions/{condition}/points.json",
        sources=script_sources("plot_bifurcation"),
    output:
        figure=report(
            "results/conditions/{condition}/figures/bifurcation.png",
            category="Continuation",
            subcategory="Identified models",
            labels={"condition": "{condition}", "figure": "bifurcation diagram"},
        ),
    log:
        "logs/conditions/{condition}/plot_condition_bifurcation.log",
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/plot_bifurcation.py"


rule build_continuation_section:
    input:
        tables=expand(
            "results/model/{parameter_set}/continuation.csv", parameter_set=PARAMETER_SETS
        ),
        points=expand("results/model/{parameter_set}/points.json", parameter_set=PARAMETER_SETS),
        figures=expand(
            "results/model/{parameter_set}/bifurcation.png", parameter_set=PARAMETER_SETS
        ),
        variant_tables=expand(
            "results/continuation/variants/{variant}/continuation.csv", variant=list(VARIANTS)
        ),
        variant_points=expand(
            "results/continuation/variants/{variant}/points.json", variant=list(VARIANTS)
        ),
        condition_tables=valid_condition_outputs("results/conditions/{condition}/continuation.csv"),
        condition_points=valid_condition_outputs("results/conditions/{condition}/points.json"),
        experiments=valid_condition_outputs("results/conditions/{condition}/experiment.csv"),
        experiment_summaries=valid_condition_outputs(
            "results/conditions/{condition}/experiment_summary.json"
        ),
        sources=script_sources("build_continuation_section"),
    output:
        section="results/report/sections/continuation.json",
    log:
        "logs/report/build_continuation_section.log",
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        parameter_sets=PARAMETER_SETS,
        variants=list(VARIANTS),
        groups=VARIANT_GROUPS,
        amplitude_voltages=CONTINUATION["amplitude_voltages"],
    script:
        "../scripts/build_continuation_section.py"
