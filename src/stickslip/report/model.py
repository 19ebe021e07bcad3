"""The report's "Model and thresholds" section: the thresholds of Section 4.1 of the paper for
every parameter set, and the friction models (Fig. 5).

The thresholds are read from the dictionaries written by ``compute_thresholds``
(:meth:`stickslip.thresholds.Thresholds.to_dict`) without assuming their exact set of keys; each
entry is shown by its shape, in the dictionary's order: a scalar quantity
(``{value: number|null, unit, description, absent_reason?}``) is a row of the thresholds table,
an interval list (``{value: [[low, high], ...], unit}``) a row of the intervals table, anything
else (friction type, flags, notes) a row of the properties table; mappings without ``value`` are
groups whose members are shown as ``group.member``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from ..model import DESCRIPTIONS, UNITS
from .html import NA, Section, details, figure_html, format_cell, html_table, paragraph, slug

#: Unit of the stability intervals (input voltage).
INTERVAL_UNIT = "V"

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


