# stickslip: friction-induced limit cycling in a drill-string set-up (Mihajlovic et al., 2006).
# Run from the repository root: `snakemake` (the profile profiles/default/ sets the cores);
# configuration: config/config.yaml, described in config/README.md.

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/ingest.smk"
include: "workflow/rules/thresholds.smk"
include: "workflow/rules/identify.smk"
include: "workflow/rules/experiment.smk"
include: "workflow/rules/continuation.smk"
include: "workflow/rules/discrepancy.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        "reports/report.html",
        CONTINUATION_FIGURES,


onsuccess:
    # Said at the end of the run too, not only in the report: nothing was analysed.
    if not ingested_valid_conditions():
        print(
            f"No valid condition in {RAW}: only the configured parameter sets were analysed. "
            "reports/report.html says why (section 'Measured data')."
        )
