"""The project's self-contained HTML report (``reports/report.html``).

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
and calls :func:`write_report`. :func:`model_section` is the section of the model stage: the
thresholds of Section 4.1 of the paper for every parameter set, and the friction models
(Fig. 5).

The thresholds are read from the dictionaries written by ``compute_thresholds``
(:meth:`stickslip.thresholds.Thresholds.to_dict`) without assuming their exact set of keys; each
entry is shown by its shape, in the dictionary's order: a scalar quantity
(``{value: number|null, unit, description, absent_reason?}``) is a row of the thresholds table,
an interval list (``{value: [[low, high], ...], unit}``) a row of the intervals table, anything
else (friction type, flags, notes) a row of the properties table; mappings without ``value`` are
groups whose members are shown as ``group.member``.
"""

from __future__ import annotations

import base64
import io
import json
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pandas as pd
from markupsafe import Markup, escape
from matplotlib.figure import Figure

from . import __version__
from .model import DESCRIPTIONS, UNITS
from .plotting import DPI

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


# -- thresholds --------------------------------------------------------------------------------
#: Key under which the ``compute_thresholds`` rule adds the documented parameter set
#: (:meth:`stickslip.model.Parameters.to_documented_dict`) to the thresholds dict.
DOCUMENTED_PARAMETERS_KEY = "parameters_with_units"

#: Top-level entries of a thresholds dict that the tables do not show (the set's name, the plain
#: parameter values, the documented parameters, the dict's notational conventions).
SKIPPED_KEYS = frozenset(
    {"name", "set", "parameter_set", "parameters", "conventions", DOCUMENTED_PARAMETERS_KEY}
)


def _as_float(x: Any) -> float | None:
    """A number; ``None`` for null; ``±inf`` for ``"inf"``, ``"-inf"``, ``"infinity"``, ``"∞"``."""
    if x is None:
        return None
    if isinstance(x, bool):
        raise TypeError(f"not a number: {x!r}")
    if isinstance(x, str):
        text = x.strip().lower().replace("−", "-")
        sign = -1.0 if text.startswith("-") else 1.0
        if text.lstrip("+-") in ("inf", "infinity", "∞"):
            return sign * math.inf
        return float(text)
    return float(x)


def _is_number(x: Any) -> bool:
    """A number, null, or a string that is a number (``"inf"`` included)."""
    try:
        _as_float(x)
    except (TypeError, ValueError):
        return False
    return True


def is_quantity(entry: Any) -> bool:
    """Whether an entry is a scalar quantity ``{"value": number|null|"inf", "unit": ...}``."""
    return isinstance(entry, Mapping) and "value" in entry and _is_number(entry["value"])


def is_interval_list(value: Any) -> bool:
    """Whether ``value`` is a list of ``[low, high]`` pairs (numbers, null or ``"inf"``)."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        return False
    return all(
        not isinstance(item, str)
        and isinstance(item, Sequence)
        and len(item) == 2
        and all(_is_number(x) for x in item)
        for item in value
    )


def format_intervals(
    intervals: Iterable[Sequence[Any]], unit: str = INTERVAL_UNIT, digits: int = 4
) -> str:
    """``[[a, b], [c, None]]`` as ``"[a, b] ∪ [c, ∞) V"``; an empty list as ``"none"``.

    A null or infinite upper end is unbounded, a null lower end is ``-∞``. Brackets do not claim
    that an end point is in or out of the interval.
    """
    parts = []
    for low, high in intervals:
        lo, hi = _as_float(low), _as_float(high)
        lo_text = "(−∞" if lo is None or math.isinf(lo) else f"[{lo:.{digits}g}"
        hi_text = "∞)" if hi is None or math.isinf(hi) else f"{hi:.{digits}g}]"
        parts.append(f"{lo_text}, {hi_text}")
    if not parts:
        return "none"
    return " ∪ ".join(parts) + (f" {unit}" if unit else "")


def _value_text(value: Any, unit: str = "") -> str:
    if isinstance(value, list | tuple):
        text = ", ".join(_value_text(v) for v in value) if value else "none"
    elif _is_number(value) and not isinstance(value, str):
        text = format_cell(None if value is None else float(value))
    else:
        text = format_cell(value)
    return f"{text} {unit}" if unit and text not in (NA, "none") else text


def _walk(thresholds: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, str, Any]]:
    """``(kind, dotted key, entry)`` for every entry of a thresholds dict, in order.

    kind ``"quantity"``: ``{value: number|null, unit, description, absent_reason?}``;
    ``"interval"``: ``{value: [[low, high], ...], unit, description}`` or a bare interval list;
    ``"property"``: anything else with a value (friction type, flags, lists, strings).
    Mappings without ``value`` are groups: their members are walked with ``group.`` prefixed.
    """
    for key, entry in thresholds.items():
        if not prefix and key in SKIPPED_KEYS:
            continue
        path = f"{prefix}{key}"
        if isinstance(entry, Mapping):
            if "value" not in entry:
                yield from _walk(entry, f"{path}.")
            elif _is_number(entry["value"]):
                yield "quantity", path, entry
            elif is_interval_list(entry["value"]):
                yield "interval", path, entry
            else:
                yield "property", path, entry
        elif is_interval_list(entry) and len(entry) > 0:
            yield "interval", path, {"value": entry, "unit": INTERVAL_UNIT}
        else:
            yield "property", path, {"value": entry}


def thresholds_table(thresholds: Mapping[str, Any]) -> pd.DataFrame:
    """The scalar quantities of a thresholds dict, in order: quantity, value, unit, description,
    note (the ``absent_reason`` of an absent quantity, whose value is empty).

    Quantities inside groups (``{"uniqueness": {"margin": {value, unit}}}``) are named
    ``uniqueness.margin``.
    """
    rows = []
    for kind, key, entry in _walk(thresholds):
        if kind != "quantity":
            continue
        value = _as_float(entry["value"])
        rows.append(
            {
                "quantity": key,
                "value": value,
                "unit": entry.get("unit", ""),
                "description": entry.get("description", ""),
                "note": entry.get("absent_reason", "") if value is None else entry.get("note", ""),
            }
        )
    return pd.DataFrame(rows, columns=["quantity", "value", "unit", "description", "note"])


def intervals_table(thresholds: Mapping[str, Any]) -> pd.DataFrame:
    """The interval entries (stability, existence) of a thresholds dict: interval, range (text,
    with unit), description."""
    rows = [
        {
            "interval": key,
            "range": format_intervals(entry["value"], unit=entry.get("unit", INTERVAL_UNIT)),
            "description": entry.get("description", ""),
        }
        for kind, key, entry in _walk(thresholds)
        if kind == "interval"
    ]
    return pd.DataFrame(rows, columns=["interval", "range", "description"])


def properties_table(thresholds: Mapping[str, Any]) -> pd.DataFrame:
    """The other entries of a thresholds dict (friction type, uniqueness flag, notes, ...):
    property, value (text, with unit), description."""
    rows = [
        {
            "property": key,
            "value": _value_text(entry["value"], entry.get("unit", "")),
            "description": entry.get("description", ""),
        }
        for kind, key, entry in _walk(thresholds)
        if kind == "property"
    ]
    return pd.DataFrame(rows, columns=["property", "value", "description"])


def parameters_table(documented: Mapping[str, Any]) -> pd.DataFrame:
    """A parameter set as parameter, value, unit, description.

    Takes the documented form ``{name, parameters: {key: {value, unit, description}}}``
    (:meth:`stickslip.model.Parameters.to_documented_dict`) or plain ``{key: value}``; units and
    descriptions missing from the input come from :data:`stickslip.model.UNITS` and
    :data:`stickslip.model.DESCRIPTIONS`.
    """
    body = documented.get("parameters", documented)
    rows = []
    for key, entry in body.items():
        if key == "name":
            continue
        meta = entry if isinstance(entry, Mapping) else {"value": entry}
        rows.append(
            {
                "parameter": key,
                "value": _as_float(meta.get("value")),
                "unit": meta.get("unit", UNITS.get(key, "")),
                "description": meta.get("description", DESCRIPTIONS.get(key, "")),
            }
        )
    return pd.DataFrame(rows, columns=["parameter", "value", "unit", "description"])


def comparison_table(thresholds_by_set: Mapping[str, Mapping[str, Any]]) -> pd.DataFrame:
    """The parameter sets side by side: quantity, unit, then one column per set.

    Rows: the scalar properties (friction type, uniqueness flag, ...), then the scalar
    quantities; each the union over the sets, in first-seen order.
    """
    units: dict[str, str] = {}
    columns: dict[str, dict[str, Any]] = {}
    for name, thresholds in thresholds_by_set.items():
        columns[name] = {}
        for kind, key, entry in _walk(thresholds):
            value = entry["value"]
            if kind == "property" and isinstance(value, str | bool):
                units.setdefault(key, entry.get("unit", ""))
                columns[name][key] = value
        for kind, key, entry in _walk(thresholds):
            if kind == "quantity":
                units.setdefault(key, entry.get("unit", ""))
                columns[name][key] = _as_float(entry["value"])
    df = pd.DataFrame({"quantity": list(units), "unit": list(units.values())})
    for name, values in columns.items():
        df[name] = pd.Series([values.get(key) for key in units], dtype=object)
    return df


def model_section(
    thresholds_by_set: Mapping[str, Mapping[str, Any]],
    friction_figures: Mapping[str, Figure | bytes | str | Path],
) -> Section:
    """The "Model and thresholds" section: per parameter set, the thresholds of Section 4.1 of
    the paper (eqs. 7, 10, 11, 16-18, 20) with units, the stability and existence intervals of
    the input voltage, the other properties (friction type, uniqueness of the equilibrium), the
    friction models (Fig. 5) and the parameters; with more than one set, a comparison table
    first.

    ``thresholds_by_set`` maps set names to thresholds dicts (as written by the
    ``compute_thresholds`` rule, see :data:`DOCUMENTED_PARAMETERS_KEY`); ``friction_figures``
    maps set names to their friction figure.
    """
    missing = set(thresholds_by_set) - set(friction_figures)
    if missing:
        raise ValueError(f"no friction figure for parameter set(s) {sorted(missing)}")
    blocks = [
        paragraph(
            "Equilibria, their stability and the thresholds on the constant input voltage u_c "
            "from Section 4.1 of Mihajlovic et al. (2006), for each parameter set. Absent "
            f"points are shown as {NA}, with the reason they do not exist."
        )
    ]
    if len(thresholds_by_set) > 1:
        blocks.append(
            html_table(comparison_table(thresholds_by_set), caption="Thresholds by parameter set")
        )
    subsections = []
    for name, thresholds in thresholds_by_set.items():
        quantities = thresholds_table(thresholds)
        if not quantities["note"].astype(bool).any():
            quantities = quantities.drop(columns="note")
        sub_blocks = []
        props = properties_table(thresholds)
        if not props.empty:
            sub_blocks.append(html_table(props, caption="Friction type and uniqueness"))
        sub_blocks.append(html_table(quantities, caption="Thresholds"))
        intervals = intervals_table(thresholds)
        if not intervals.empty:
            sub_blocks.append(html_table(intervals, caption="Intervals of the input voltage u_c"))
        sub_blocks.append(
            figure_html(
                friction_figures[name],
                caption=f"Friction models of parameter set '{name}' (cf. Fig. 5): (a) upper "
                "disc, eq. (3); (b) lower disc, eq. (4). The vertical segment at ω = 0 is the "
                "static interval [-T_c(0-), T_c(0+)] of eq. (2).",
                alt=f"friction models, {name}",
            )
        )
        documented = thresholds.get(DOCUMENTED_PARAMETERS_KEY, thresholds.get("parameters"))
        if isinstance(documented, Mapping):
            sub_blocks.append(details("Parameters", html_table(parameters_table(documented))))
        subsections.append(
            Section(
                title=f"Parameter set: {name}",
                blocks=tuple(sub_blocks),
                anchor=f"model-{slug(name)}",
            )
        )
    return Section(
        title="Model and thresholds",
        blocks=tuple(blocks),
        subsections=tuple(subsections),
        anchor="model",
    )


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
    stickslip version; ``commit`` is the git commit of the code (:func:`stickslip.tracking.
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
        loader=jinja2.PackageLoader("stickslip", "templates"),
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


def data_section(records: Sequence[Mapping[str, Any]], raw_dir: str = "data/raw") -> Section:
    """The "Measured data" section: the conditions and runs the loader found (or rejected).

    ``records`` are the ``results/conditions/<condition>/ingest.json`` of every condition folder
    (:func:`stickslip.workflow.ingest_condition`).
    """
    if not records:
        return Section(title="Measured data", anchor="data", blocks=(paragraph(
            f"No condition folders were found in {raw_dir}. Add one folder per condition in "
            "the format of docs/data-format.md."),))
    overview = pd.DataFrame([{
        "condition": r["condition"],
        "status": "valid" if r["valid"] else f"REJECTED ({len(r['problems'])} problems)",
        "normal force [N]": r["info"]["normal_force_N"] if r["valid"] else None,
        "temperature [°C]": "–".join(f"{x:g}" for x in r["info"]["temperature_C"])
        if r["valid"] else None,
        "lubricant": r["info"]["lubricant"] if r["valid"] else None,
        "runs": len(r["runs"]),
        "identification": sum(x["purpose"] == "identification" for x in r["runs"]),
        "steady_state": sum(x["purpose"] == "steady_state" for x in r["runs"]),
        "checksum": r["checksum"][:12],
    } for r in records])
    blocks = [
        paragraph(f"Condition folders found in {raw_dir}, validated by the loader before any "
                  "computation. A rejected condition is not analysed and its earlier results "
                  "are deleted; its problems are listed below."),
        html_table(overview, caption="Conditions"),
    ]
    subsections = []
    for r in records:
        if r["valid"]:
            runs = pd.DataFrame(r["runs"])[["run", "purpose", "u_c", "start", "duration_s",
                                            "sample_rate_Hz", "n_samples", "started_at"]]
            runs = runs.rename(columns={"u_c": "u_c [V]", "duration_s": "duration [s]",
                                        "sample_rate_Hz": "sample rate [Hz]",
                                        "n_samples": "samples", "started_at": "started at"})
            known = ", ".join(f"{k} = {v:g}" for k, v in r["info"]["known"].items())
            sub_blocks = [paragraph(f"Known parameters: {known}."
                                    + (f" Notes: {r['info']['notes']}" if r["info"]["notes"]
                                       else "")),
                          details(f"Runs ({len(runs)}, in recorded order)",
                                  html_table(runs, float_format="{:.4g}"))]
        else:
            problems = pd.DataFrame({"problem": r["problems"]})
            deleted = r.get("deleted_stale_results") or []
            sub_blocks = [paragraph("This condition was rejected by the loader: fix the "
                                    "problems below and rerun. "
                                    + (f"Deleted {len(deleted)} stale result(s)." if deleted
                                       else "")),
                          html_table(problems, caption="Problems")]
        subsections.append(Section(title=f"Condition: {r['condition']}",
                                   blocks=tuple(sub_blocks),
                                   anchor=f"data-{slug(r['condition'])}"))
    return Section(title="Measured data", blocks=tuple(blocks), subsections=tuple(subsections),
                   anchor="data")


def identification_section(documents: Mapping[str, Mapping[str, Any]],
                           fit_figures: Mapping[str, Figure | bytes | str | Path],
                           comparison_figure: Figure | bytes | str | Path | None) -> Section:
    """The "Identified models" section: per condition the parameter table with standard errors
    and 95 % intervals, fit statistics, warnings, and the measured friction with the fitted law
    (Figs. 5, 14, 17); all conditions' lower-disc friction on one plot.

    ``documents`` maps condition names to their ``params.json`` documents
    (:meth:`stickslip.identify.IdentificationResult.to_dict`).
    """
    if not documents:
        return Section(title="Identified models", anchor="identification", blocks=(paragraph(
            "No valid condition to identify a model from."),))
    blocks = [paragraph(
        "Parameters of model (1)-(4) identified from each condition's logs by nonlinear least "
        "squares: a weak-form equation-error fit (no differentiated encoder signals), refined by "
        "multiple shooting of the exact simulator over the slip phases (stickslip.identify). "
        "Parameters marked shared are estimated jointly from all conditions that may share "
        "them (a condition whose drive-side estimates disagree with the others' is "
        "quarantined and identified alone); a parameter the data do not determine is held at "
        "a documented value and marked undetermined, without a standard error. Standard errors "
        "are the larger of the Jacobian estimate and a block bootstrap over slip phases; "
        "intervals are value ± 1.96 standard errors.")]
    summary = pd.DataFrame([
        {"condition": name,
         **{key: doc["parameters"][key]["value"] for key in ("T_sl", "T_cl", "omega_sl",
                                                              "delta_sl", "b_l")},
         "rms θ_l [counts]": doc["statistics"].get("rms_theta_l_counts"),
         "warnings": len(doc["warnings"])}
        for name, doc in documents.items()])
    blocks.append(html_table(summary, caption="Lower-disc friction by condition (eq. 4)"))
    if comparison_figure is not None:
        blocks.append(figure_html(comparison_figure, caption="Identified lower-disc friction "
                                  "T_cl(ω_l) of all conditions (cf. Figs. 14 and 17).",
                                  alt="lower-disc friction of all conditions"))
    subsections = []
    for name, doc in documents.items():
        rows = []
        for key, entry in doc["parameters"].items():
            rows.append({
                "parameter": key, "value": entry["value"], "unit": entry["unit"],
                "standard error": entry.get("standard_error"),
                "95 % interval": (f"[{entry['ci95'][0]:.5g}, {entry['ci95'][1]:.5g}]"
                                  if entry.get("ci95") else None),
                "status": entry.get("status", ""),
                "SE Jacobian": entry.get("standard_error_jacobian"),
                "SE bootstrap": entry.get("standard_error_bootstrap"),
            })
        stats = pd.DataFrame([{"statistic": k, "value": v}
                              for k, v in doc["statistics"].items()])
        sub_blocks = []
        if doc.get("estimated"):
            sub_blocks.append(paragraph(
                f"Estimated {doc['estimated']}"
                + (f": {doc['quarantine_reason']}." if doc.get("quarantine_reason") else ".")))
        sub_blocks.append(html_table(pd.DataFrame(rows), caption="Identified parameters"))
        if doc.get("undetermined"):
            held = pd.DataFrame([{"parameter": key, "held at": doc["parameters"][key]["value"],
                                  "because": doc["parameters"][key].get("held_at", ""),
                                  "why not determined": why}
                                 for key, why in doc["undetermined"].items()])
            sub_blocks.append(html_table(held, caption="Not determined by the data: held, not "
                                         "estimated (no standard error)"))
        if doc["warnings"]:
            sub_blocks.append(html_table(pd.DataFrame({"warning": doc["warnings"]}),
                                         caption="Warnings"))
        if name in fit_figures:
            sub_blocks.append(figure_html(fit_figures[name], caption=(
                f"Lower-disc friction of {name}: measured samples (φ-weighted window means "
                "of the friction torque from the equation of motion) and the identified law "
                "with its static interval."), alt=f"friction fit, {name}"))
        sub_blocks.append(details("Fit statistics", html_table(stats)))
        subsections.append(Section(title=f"Condition: {name}", blocks=tuple(sub_blocks),
                                   anchor=f"identification-{slug(name)}"))
    return Section(title="Identified models", blocks=tuple(blocks),
                   subsections=tuple(subsections), anchor="identification")
