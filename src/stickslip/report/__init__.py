"""The report layer: every figure, section and the HTML report, built from result files.

The science subpackages compute and write result files (JSON, CSV; documented in the README's
"Outputs and units"); nothing here computes science, and nothing in them imports this package
(``tests/test_architecture.py`` holds both). Modules:

- :mod:`~stickslip.report.html` -- sections, blocks, tables, embedded figures, the document;
- :mod:`~stickslip.report.style` -- the one visual style of every figure;
- one module per section: :mod:`~stickslip.report.data` ("Measured data"),
  :mod:`~stickslip.report.model` ("Model and thresholds"),
  :mod:`~stickslip.report.identification` ("Identified models"),
  :mod:`~stickslip.report.continuation` ("Bifurcation analysis"),
  :mod:`~stickslip.report.experiment` ("Experimental bifurcation diagrams", with its figures,
  cf. Figs. 12-13),
  :mod:`~stickslip.report.summary` (summary, comparison of the conditions, provenance);
- figures: :mod:`~stickslip.report.friction` (friction laws), :mod:`~stickslip.report.diagrams`
  (bifurcation diagrams, Figs. 9-12);
- :mod:`~stickslip.report.tracking` -- ``results/summary.csv``, its history, provenance.

The names of :mod:`~stickslip.report.html` are importable from here (``from stickslip.report
import Section``).
"""

from .html import (
    NA,
    NOWRAP_COLUMNS,
    RUN_DEPENDENT_CLASS,
    Report,
    Section,
    dangling_links,
    details,
    failure_text,
    figure_html,
    flatten_config,
    format_cell,
    html_table,
    paragraph,
    png_bytes,
    png_data_uri,
    render_html,
    run_dependent,
    save_png,
    short_commit,
    slug,
    strip_png_metadata,
    with_failures,
    without_run_dependent,
    write_report,
)

__all__ = [
    "NA", "NOWRAP_COLUMNS", "RUN_DEPENDENT_CLASS", "Report", "Section", "dangling_links",
    "details", "failure_text", "figure_html", "flatten_config", "format_cell", "html_table",
    "paragraph", "png_bytes", "png_data_uri", "render_html", "run_dependent", "save_png",
    "short_commit", "slug", "strip_png_metadata", "with_failures", "without_run_dependent",
    "write_report",
]
