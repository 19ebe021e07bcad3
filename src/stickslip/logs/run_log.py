"""Reading one run's log: its header (missing, doubled or unnamed columns), its table (parser
errors named by line), its numeric columns (empty, non-numeric and non-finite cells named by
row), then the content checks of :mod:`stickslip.logs.checks` (:func:`check_log`)."""

from __future__ import annotations

import csv
import io
import re
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from .checks import check_arrays
from .files import read_text
from .manifest import ManifestRow
from .messages import MAX_LISTED, Collector, cut, names_text, quote, rows_text, separator_hint
from .settings import LoaderSettings
from .vocabulary import LOG_COLUMNS, is_gzip_name

FloatArray = npt.NDArray[np.float64]

__all__ = ["check_log"]


# -- a run's log ---------------------------------------------------------------------------------
def _header(text: str) -> list[str]:
    """The names of a log's header (its first non-empty line), stripped, as written: pandas
    renames a second ``theta_l`` to ``theta_l.1`` and an empty name to ``Unnamed: 4``.
    Raises ``csv.Error`` for a line that is no CSV record (a field over 128 KiB)."""
    for record in csv.reader(io.StringIO(text), skipinitialspace=True):
        if record:
            return [c.strip() for c in record]
    return []


def _read_table(text: str, names: Sequence[str], *, as_text: bool) -> pd.DataFrame:
    """The log as a frame, its columns named as in the header (``names``)."""
    kwargs: dict[str, Any] = {"sep": ",", "skipinitialspace": True, "index_col": False}
    if as_text:
        kwargs.update(dtype=object, keep_default_na=False)
    df = pd.read_csv(io.StringIO(text), **kwargs)
    columns = [str(c).strip() for c in df.columns]
    df.columns = list(names) if len(names) == len(columns) else columns
    return df


#: pandas' message for a line with more fields than the header.
_FIELDS_ERROR = re.compile(r"Expected (\d+) fields in line (\d+), saw (\d+)")


def _parser_problem(err: Exception, shown: str, gz: bool, out: Collector) -> None:
    """A pandas parser error as a problem (a line with too many fields named by its line)."""
    text = str(err).strip()
    match = _FIELDS_ERROR.search(text)
    if match:
        expected, line, saw = match.groups()
        out.add(
            shown,
            f"line {line}",
            f"has {saw} fields but the header has {expected}; expected {expected} fields "
            "separated by ',' in every line (a decimal comma? write numbers with '.')",
        )
        return
    out.add(shown, None, f"cannot be read as CSV{' (gzip)' if gz else ''}: {cut(text, 200)}")


def _numeric_columns(
    text_of_file: str, names: Sequence[str], df: pd.DataFrame, shown: str, out: Collector
) -> dict[str, FloatArray] | None:
    """The required columns as float arrays; reports non-numeric, empty and non-finite cells."""
    arrays: dict[str, FloatArray] = {}
    fast = True
    for c in LOG_COLUMNS:
        if not pd.api.types.is_numeric_dtype(df[c].dtype):
            fast = False
            break
        arr = df[c].to_numpy(dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            fast = False
            break
        arrays[c] = arr
    if fast:
        return arrays
    text = _read_table(text_of_file, names, as_text=True)
    ok = True
    for c in LOG_COLUMNS:
        cells = text[c].astype(str).str.strip()
        values = pd.to_numeric(cells, errors="coerce").to_numpy(dtype=np.float64)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size == 0:
            arrays[c] = values
            continue
        ok = False
        empty, nonnumeric, nonfinite = [], [], []
        for k in bad:
            cell = cells.iloc[k]
            if cell == "":
                empty.append(k)
            else:
                try:
                    float(cell)
                except ValueError:
                    nonnumeric.append(k)
                else:
                    nonfinite.append(k)
        for kind, idx, expected in (
            ("empty cell", empty, "a number in every row"),
            ("non-numeric value", nonnumeric, "plain numbers (decimal point '.', no units)"),
            ("NaN/inf value", nonfinite, "finite numbers; drop or repair the affected samples"),
        ):
            if idx:
                rows = [int(k) + 1 for k in idx]
                idx5 = idx[:MAX_LISTED]
                labels = None if kind == "empty cell" else [quote(cells.iloc[k]) for k in idx5]
                out.add(
                    shown,
                    f"column {c!r}",
                    f"{len(idx)} {kind}{'s' if len(idx) > 1 else ''} "
                    f"at {rows_text(rows, labels)}; expected {expected}",
                )
    return arrays if ok else None


def check_log(
    path: Path, shown: str, row: ManifestRow | None, s: LoaderSettings, out: Collector
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]] | None:
    """Read and check one log; returns (required columns, extra numeric channels) when clean."""
    n_before = len(out.problems)
    gz = is_gzip_name(path.name)
    text = read_text(path, shown, s, out)
    if text is None:
        return None
    empty = f"is empty; expected a header {','.join(LOG_COLUMNS)} and samples"
    try:
        names = _header(text)
    except csv.Error as err:
        out.add(
            shown,
            "header",
            f"cannot be read as CSV ({cut(str(err), 200)}); expected a header "
            f"{','.join(LOG_COLUMNS)}",
        )
        return None
    if not names:
        out.add(shown, None, empty)
        return None
    missing = [c for c in LOG_COLUMNS if c not in names]
    if missing:
        hint = separator_hint(names)
        if not hint and all(_looks_numeric(c) for c in names):
            hint = " (the first line must be the header)"
        out.add(
            shown,
            "header",
            f"missing column(s) {', '.join(missing)}; found "
            f"{names_text(names)}; expected {','.join(LOG_COLUMNS)}{hint}",
        )
        return None
    twice = {n: [i + 1 for i, m in enumerate(names) if m == n]
             for n, k in Counter(names).items() if k > 1 and n}
    if twice:
        listed = "; ".join(
            f"{cut(n)!r} at columns {', '.join(map(str, cols[:MAX_LISTED]))}"
            for n, cols in list(twice.items())[:MAX_LISTED]
        )
        out.add(
            shown,
            "header",
            f"column name(s) given more than once: {listed}; each column must be named once "
            "(which one holds the data is otherwise a guess): rename or delete the extra ones",
        )
        return None
    try:
        df = _read_table(text, names, as_text=False)
    except pd.errors.EmptyDataError:
        out.add(shown, None, empty)
        return None
    except pd.errors.ParserError as err:
        _parser_problem(err, shown, gz, out)
        return None
    if len(df) == 0:
        out.add(shown, None, f"has a header but no samples; expected at least {s.min_samples}")
        return None
    arrays = _numeric_columns(text, names, df, shown, out)
    if arrays is None:
        return None
    # A column without a name (a trailing ',' on every line, say) is ignored: pandas would
    # invent one ("Unnamed: 4").
    channels = {
        str(c): df[c].to_numpy(dtype=np.float64)
        for c in df.columns
        if c and c not in LOG_COLUMNS and pd.api.types.is_numeric_dtype(df[c].dtype)
    }
    # A corrupt cell such as 1e308 overflows differences to inf: no warnings, the checks say it.
    with np.errstate(over="ignore", invalid="ignore"):
        check_arrays(arrays, shown, row, s, out)
    return (arrays, channels) if len(out.problems) == n_before else None


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
