# Default workflow profile (used automatically when snakemake runs from the repository root).
cores: 2
show-failed-logs: true
# Rerun a job when an input is newer (mtime; the package sources are inputs), its params, its
# input set or its code changed. No software-env trigger: the pipeline runs in the project venv.
rerun-triggers: [mtime, params, input, code]
