"""The report's HTML: sections, blocks, tables, embedded figures, and the whole document.

A report is a header (title, package version, git commit) followed by a table of contents and a
list of :class:`Section`\\ s. The report is a pure function of its inputs: it holds no generation
time (the commit and the provenance section say what made it), and its figures are PNGs without
metadata, so identical inputs give an identical file -- except the blocks made with
:func:`run_dependent` (the measured time per stage), which :func:`without_run_dependent` removes
for a comparison. A section has a title, a sequence of HTML *blocks* and optional
subsections. Blocks are made by the helpers below, which escape every piece of text they are
given, so a block is trusted markup:

- :func:`paragraph` -- a paragraph of text;
- :func:`html_table` -- a :class:`pandas.DataFrame` as a styled table, with an optional caption;
- :func:`figure_html` -- a matplotlib :class:`~matplotlib.figure.Figure`, PNG bytes or a PNG file,
  embedded as a base64 ``data:`` URI (the report is one file, with no external resources);
- :func:`details` -- blocks folded under a summary line;
- :func:`run_dependent` -- blocks whose content changes from run to run (timings).

Each pipeline stage contributes one section. In the workflow a stage's rule writes its section
to ``results/report/sections/<stage>.json`` (:meth:`Section.to_json`), and the ``render_report``
rule reads them all, in the order listed in ``workflow/rules/common.smk`` (``REPORT_SECTIONS``),
and calls :func:`write_report`.
"""

from __future__ import annotations

import base64
import io
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd
from markupsafe import Markup, escape
from matplotlib.figure import Figure

from .. import __version__
from .style import DPI

#: Text shown for a missing value in tables.
NA = "—"

#: Columns whose cells :func:`html_table` does not break across lines, unless told otherwise.
NOWRAP_COLUMNS: tuple[str, ...] = ("value", "unit", "range")

#: Unit of the stability intervals (input voltage).
INTERVAL_UNIT = "V"

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: PNG chunks that carry metadata (software, time, comments) and are dropped on embedding.
_PNG_METADATA_CHUNKS = frozenset({b"tEXt", b"zTXt", b"iTXt", b"tIME"})
#: CSS class of the blocks made by :func:`run_dependent`.
RUN_DEPENDENT_CLASS = "run-dependent"
_TEMPLATE = "report.html.j2"


# -- sections ----------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Section:
    """One section of the report.

    Attributes
    ----------
    title
        Heading (plain text; escaped when rendered).
    blocks
        Trusted HTML fragments, in order, as made by :func:`paragraph`, :func:`html_table`,
        :func:`figure_html`, :func:`details`.
    subsections
        Nested sections, rendered after ``blocks`` one heading level lower.
    anchor
        HTML id of the heading; derived from ``title`` when empty (made unique on rendering).
    """

    title: str
    blocks: tuple[str, ...] = ()
    subsections: tuple[Section, ...] = ()
    anchor: str = ""

    def __post_init__(self) -> None:
        if not self.title.strip():
            raise ValueError("a report section needs a non-empty title")
        # Accept lists from callers (and from JSON) but store tuples: sections are immutable.
        object.__setattr__(self, "blocks", tuple(str(b) for b in self.blocks))
        object.__setattr__(self, "subsections", tuple(self.subsections))

    def to_dict(self) -> dict[str, Any]:
        return {
            "title": self.title,
            "anchor": self.anchor,
            "blocks": list(self.blocks),
            "subsections": [s.to_dict() for s in self.subsections],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Section:
        unknown = set(data) - {"title", "anchor", "blocks", "subsections"}
        if unknown or "title" not in data:
            raise ValueError(
                f"not a report section: expected keys title, blocks, subsections, anchor; "
                f"got {sorted(data)}"
            )
        return cls(
            title=str(data["title"]),
            blocks=tuple(data.get("blocks", ())),
            subsections=tuple(cls.from_dict(s) for s in data.get("subsections", ())),
            anchor=str(data.get("anchor", "")),
        )

    def to_json(self, path: str | Path) -> Path:
        """Write the section as JSON (the file a stage's report rule outputs)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> Section:
        try:
            return cls.from_dict(json.loads(Path(path).read_text()))
        except (ValueError, TypeError) as err:
            raise ValueError(f"{path}: {err}") from None


# -- blocks ------------------------------------------------------------------------------------
def paragraph(text: str) -> str:
    """A paragraph of plain text (escaped)."""
    return f"<p>{escape(text)}</p>"


def details(summary: str, *blocks: str, open: bool = False) -> str:
    """``blocks`` folded under a clickable ``summary`` line."""
    attr = " open" if open else ""
    body = "\n".join(blocks)
    return f"<details{attr}><summary>{escape(summary)}</summary>\n{body}\n</details>"


def run_dependent(*blocks: str) -> str:
    """``blocks`` marked as changing from run to run with identical inputs (measured times);
    :func:`without_run_dependent` removes them, e.g. to compare two reports."""
    body = "\n".join(blocks)
    return f'<div class="{RUN_DEPENDENT_CLASS}">\n{body}\n</div>'


_RUN_DEPENDENT_RE = re.compile(
    rf'<div class="{RUN_DEPENDENT_CLASS}">\n.*?\n</div>(?=\n|$)', flags=re.DOTALL)


def without_run_dependent(html: str) -> str:
    """``html`` without the blocks made by :func:`run_dependent` (they hold no ``<div>``)."""
    return _RUN_DEPENDENT_RE.sub(f'<div class="{RUN_DEPENDENT_CLASS}"></div>', html)


def html_table(
    df: pd.DataFrame,
    *,
    caption: str | None = None,
    index: bool = False,
    float_format: str = "{:.5g}",
    na_rep: str = NA,
    css_class: str = "data",
    nowrap: Sequence[str] = NOWRAP_COLUMNS,
    links: Mapping[str, Mapping[Any, str]] | None = None,
) -> str:
    """``df`` as a styled HTML table (cells escaped; styling from the report's stylesheet).

    Cells are shown with :func:`format_cell` (floats with ``float_format``, null/NaN as
    ``na_rep``, infinity as ``∞``). Cells of the columns named in ``nowrap`` are not broken
    across lines. A ``caption`` goes above the table; ``index`` shows the index as a column.
    ``links`` maps a column to ``{cell value: anchor}``: those cells link to ``#anchor`` in the
    report.
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"html_table needs a pandas DataFrame, got {type(df).__name__}")
    frame = df.reset_index() if index else df
    columns = [str(c) for c in frame.columns]
    head = "".join(f"<th>{escape(c)}</th>" for c in columns)
    attrs = [' class="nowrap"' if c in nowrap else "" for c in columns]
    targets = [dict((links or {}).get(c, {})) for c in columns]
    rows = []
    for row in frame.itertuples(index=False, name=None):
        cells = []
        for v, attr, target in zip(row, attrs, targets, strict=True):
            text = escape(format_cell(v, float_format=float_format, na_rep=na_rep))
            if target.get(v):
                text = Markup(f'<a href="#{escape(target[v])}">{text}</a>')
            cells.append(f"<td{attr}>{text}</td>")
        rows.append(f"<tr>{''.join(cells)}</tr>")
    body = "\n".join(rows)
    cap = f"<figcaption>{escape(caption)}</figcaption>\n" if caption else ""
    return (
        f'<figure class="table">\n{cap}<table class="{escape(css_class)}">\n'
        f"<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>\n</figure>"
    )


def format_cell(value: Any, *, float_format: str = "{:.5g}", na_rep: str = NA) -> str:
    """Text of one table cell: numbers with ``float_format``, ``None``/NaN as ``na_rep``."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or value is pd.NA or value is pd.NaT:
        return na_rep
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return na_rep
        if math.isinf(value):
            return "∞" if value > 0 else "−∞"
        return float_format.format(value)
    return str(value)


def png_bytes(figure: Figure | bytes | str | Path, dpi: float = DPI) -> bytes:
    """PNG data of a matplotlib ``Figure``, of PNG ``bytes`` (checked) or of a PNG file."""
    if isinstance(figure, Figure):
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None})
        data = buffer.getvalue()
        source = "figure"
    elif isinstance(figure, bytes):
        data, source = figure, "bytes"
    elif isinstance(figure, str | Path):
        path = Path(figure)
        if not path.is_file():
            raise FileNotFoundError(f"figure file {path} does not exist")
        data, source = path.read_bytes(), str(path)
    else:
        raise TypeError(
            f"cannot embed a {type(figure).__name__}: give a matplotlib Figure, PNG bytes or a "
            "PNG file path"
        )
    if not data.startswith(_PNG_SIGNATURE):
        raise ValueError(f"{source} is not PNG data (the report embeds PNG images only)")
    return strip_png_metadata(data)


def strip_png_metadata(data: bytes) -> bytes:
    """PNG ``data`` without its text and time chunks (matplotlib writes its version there), so
    that the same image gives the same bytes whatever wrote it, and when."""
    out, pos = [data[:8]], 8
    while pos < len(data):
        if pos + 12 > len(data):
            raise ValueError("truncated PNG data")
        length = int.from_bytes(data[pos:pos + 4], "big")
        end = pos + 12 + length
        if data[pos + 4:pos + 8] not in _PNG_METADATA_CHUNKS:
            out.append(data[pos:end])
        pos = end
    return b"".join(out)


def save_png(figure: Figure | bytes | str | Path, path: str | Path, dpi: float = DPI) -> Path:
    """Write a figure as PNG without metadata (:func:`png_bytes`): the same figure gives the
    same bytes."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png_bytes(figure, dpi))
    return path


def png_data_uri(figure: Figure | bytes | str | Path, dpi: float = DPI) -> str:
    """``data:image/png;base64,...`` URI of a figure (see :func:`png_bytes`)."""
    return "data:image/png;base64," + base64.b64encode(png_bytes(figure, dpi)).decode("ascii")


def figure_html(
    figure: Figure | bytes | str | Path,
    *,
    caption: str | None = None,
    alt: str = "",
    dpi: float = DPI,
) -> str:
    """A figure embedded as a base64 PNG, with an optional caption below it."""
    uri = png_data_uri(figure, dpi)
    cap = f"\n<figcaption>{escape(caption)}</figcaption>" if caption else ""
    alt_text = escape(alt or caption or "figure")
    return f'<figure class="plot">\n<img src="{uri}" alt="{alt_text}">{cap}\n</figure>'


# -- the whole report --------------------------------------------------------------------------
def slug(text: str) -> str:
    """An HTML id from ``text``: lower case, ``-`` between words."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def flatten_config(config: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str]]:
    """``{"a": {"b": 1}}`` as ``[("a.b", "1")]``, in order (lists shown inline)."""
    rows: list[tuple[str, str]] = []
    for key, value in config.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            rows.extend(flatten_config(value, f"{dotted}."))
        else:
            rows.append((dotted, json.dumps(value) if not isinstance(value, str) else value))
    return rows


@dataclass(frozen=True, slots=True)
class Report:
    """The header and sections of a report (see :func:`render_html`).

    ``config``, if not empty, is shown folded in the header (the pipeline shows the resolved
    configuration in its provenance section instead); ``version`` defaults to the installed
    stickslip version; ``commit`` is the git commit of the code (:func:`stickslip.report.tracking.
    git_commit`), shown in the header when given. There is no generation time: identical
    inputs give an identical report.
    """

    title: str
    sections: tuple[Section, ...]
    config: Mapping[str, Any] = field(default_factory=dict)
    version: str = __version__
    commit: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "sections", tuple(self.sections))


def _unique_anchors(sections: Sequence[Section], seen: set[str] | None = None) -> list[dict]:
    """Sections as template dicts with unique ``id``s (``-2``, ``-3``... on clashes)."""
    seen = set() if seen is None else seen
    out = []
    for s in sections:
        base = s.anchor or slug(s.title)
        anchor, i = base, 2
        while anchor in seen:
            anchor, i = f"{base}-{i}", i + 1
        seen.add(anchor)
        out.append(
            {
                "title": s.title,
                "id": anchor,
                "blocks": [Markup(b) for b in s.blocks],
                "subsections": _unique_anchors(s.subsections, seen),
            }
        )
    return out


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("stickslip.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def short_commit(commit: str) -> str:
    """``commit`` shortened to 12 hex digits, keeping a ``-dirty`` suffix."""
    head, dirty, _ = commit.partition("-dirty")
    if re.fullmatch(r"[0-9a-f]{13,40}", head):
        head = head[:12]
    return head + dirty


def dangling_links(html: str) -> list[str]:
    """The internal link targets (``href="#x"``) of ``html`` that no element has as ``id``."""
    ids = set(re.findall(r'\sid="([^"]+)"', html))
    return sorted({t for t in re.findall(r'href="#([^"]*)"', html) if t not in ids})


def render_html(report: Report) -> str:
    """The report as one self-contained HTML document (template ``templates/report.html.j2``).

    Raises ``ValueError`` if an internal link points to no element of the report.
    """
    template = _environment().get_template(_TEMPLATE)
    html = template.render(
        title=report.title,
        version=report.version,
        commit=short_commit(report.commit) if report.commit else "",
        config_rows=flatten_config(report.config),
        sections=_unique_anchors(report.sections),
    )
    missing = dangling_links(html)
    if missing:
        raise ValueError(f"the report links to anchors that no section has: {missing}; give "
                         "the sections these anchors or drop the links")
    return html


def write_report(
    path: str | Path,
    title: str,
    sections: Iterable[Section | str | Path],
    config: Mapping[str, Any] | None = None,
    commit: str = "",
) -> Path:
    """Render a report and write it to ``path``; ``sections`` are :class:`Section`\\ s or paths
    of section JSON files (:meth:`Section.to_json`), in report order."""
    loaded = tuple(s if isinstance(s, Section) else Section.load(s) for s in sections)
    html = render_html(Report(title=title, sections=loaded, config=dict(config or {}),
                              commit=commit))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html, encoding="utf-8")
    return path


# -- stage sections ----------------------------------------------------------------------------
def failure_text(record: Mapping[str, Any]) -> str:
    """One sentence for a job that failed or was skipped
    (:func:`stickslip.workflow.status_document`)."""
    stage, status = record.get("stage") or "this", record.get("status", "failed")
    text = f"The {stage} stage {status} for this condition: {record.get('message', '')}"
    return text + (f" (log: {record['log']})" if record.get("log") else "")


def with_failures(section: Section, failures: Mapping[str, Mapping[str, Any]],
                  anchor_prefix: str) -> Section:
    """``section`` plus one subsection per condition whose job failed or was skipped, saying
    what failed and why, and where its log is."""
    if not failures:
        return section
    notice = paragraph(f"Not shown for {len(failures)} condition(s), whose results are "
                       f"missing: {', '.join(failures)} (see below).")
    subs = tuple(Section(title=f"Condition: {name}", anchor=f"{anchor_prefix}-{slug(name)}",
                         blocks=(paragraph(failure_text(record)),))
                 for name, record in failures.items())
    return Section(title=section.title, anchor=section.anchor,
                   blocks=(*section.blocks, notice), subsections=(*section.subsections, *subs))


