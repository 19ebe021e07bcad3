"""Experiment tracking and provenance: ``results/summary.csv``, its append-only history, the
time per stage, file checksums, the software versions and the git commit.

``results/summary.csv``
    One row per valid condition, sorted by normal force, temperature band and name; written by
    the ``summarise_conditions`` rule (:func:`summary_frame`, :func:`write_summary`). Identical
    inputs give identical bytes: no time, fixed row and column order, numbers with 10
    significant digits (``%.10g``), ``\\n`` line ends. An empty cell is a quantity that does not
    exist (the stage's JSON file says why: e.g. no Hopf point, no vibration seen) or, for
    ``verdict``, a stage not computed yet. Columns:

    ``data_checksum``
        The key: SHA-256 over the relative paths and bytes of every file of the condition's
        raw-data folder (:func:`stickslip.workflow.folder_checksum`, from ``ingest.json``).
    ``condition``
        Name of the condition folder (``ConditionInfo.id``).
    ``normal_force_N``
        Normal force at the brake [N].
    ``temperature_low_C``, ``temperature_high_C``
        Laboratory temperature band [°C].
    ``<p>``, ``<p>_ci95_low``, ``<p>_ci95_high``
        For every parameter identified from the logs (``params.json`` entries with a 95 %
        interval: the shared ones and the lower-disc friction per condition), its estimate and
        95 % interval, in the units of Table 1 of the paper (:data:`stickslip.model.UNITS`):
        ``J_u``, ``J_A`` [kg m^2/rad]; ``T_su``, ``dT_su``, ``T_sl``, ``T_cl`` [N m];
        ``b_u``, ``db_u``, ``b_l`` [N m s/rad]; ``k_theta`` [N m/rad]; ``omega_sl`` [rad/s];
        ``delta_sl`` [-].
    ``u_E_V``
        End of the equilibrium set of the identified model, eq. (7) [V].
    ``u_h1_V``, ``u_h2_V``
        Its Hopf bifurcation voltages, eq. (16) [V].
    ``E_model_V``
        Input voltage of the discontinuous fold bifurcation E of its bifurcation diagram [V]
        (``points.json``): above it no stick-slip orbit exists.
    ``E_experiment_V``, ``E_experiment_low_V``, ``E_experiment_high_V``
        The voltage above which no torsional vibration is seen in the steady-state runs, and
        the bracket ``(low, high]`` the grid of voltages puts on it [V]
        (``experiment_summary.json``, ``no_vibration_above``).
    ``verdict``
        The verdict of the discrepancy stage (``discrepancy.json``): its labels joined by
        ``;``, e.g. ``frictional_memory`` or ``none``; empty when not computed.
    ``failures``
        The stages that failed, or did not run because an earlier one failed, for this
        condition, joined by ``;`` as ``stage: status`` (e.g. ``identification: failed``);
        empty when every stage ran. Their cells are empty; the stage's JSON file says why.

``results/summary_history.csv``
    Append-only, in long form so that its columns never change when the summary's do:
    ``entry`` (1, 2, ...: one per run that changed something), ``recorded_at`` (UTC, ISO 8601,
    the only time in the results), ``condition``, ``data_checksum``, ``column`` (a summary
    column) and ``value`` (its cell, as in ``summary.csv``). A run appends, under a new entry,
    the whole summary row of every condition whose row differs from the condition's latest row
    in the history (new data, or the same data with changed results); a run that changes
    nothing appends nothing. Old rows are never rewritten: :func:`append_history` copies the
    old bytes unchanged, adds the new lines and replaces the file atomically.

    The history is deliberately not a Snakemake output: Snakemake deletes a job's outputs
    before it runs the job (and ``--delete-all-output`` deletes them), which would lose the
    history. The ``summarise_conditions`` rule writes it as a side file and is its only
    writer; Snakemake's lock on the working directory keeps two runs from writing at once; and
    since an append is idempotent (an unchanged row is not appended again), a job that is
    interrupted and rerun cannot duplicate an entry.

    A history that cannot be read (:class:`HistoryError`: damaged, emptied, edited by hand,
    another file in its place) is left exactly as it is: nothing is appended on top of it and
    nothing of it is rewritten, while ``results/summary.csv`` and the report are still made
    and say what is wrong, in which line, and what to do (see :func:`read_history`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from glob import glob
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from ..logs import Problem, cut, quote
from ..results import failure_of

#: Columns of the summary before the parameters, and after them.
LEADING_COLUMNS: tuple[str, ...] = (
    "data_checksum", "condition", "normal_force_N", "temperature_low_C", "temperature_high_C")
TRAILING_COLUMNS: tuple[str, ...] = (
    "u_E_V", "u_h1_V", "u_h2_V", "E_model_V", "E_experiment_V", "E_experiment_low_V",
    "E_experiment_high_V", "verdict", "failures")

#: Columns of ``summary_history.csv``.
HISTORY_COLUMNS: tuple[str, ...] = (
    "entry", "recorded_at", "condition", "data_checksum", "column", "value")

#: Separator of the verdict labels in the ``verdict`` column.
VERDICT_SEPARATOR = ";"

#: Packages whose versions the provenance lists.
SOFTWARE = ("stickslip", "snakemake", "numpy", "scipy", "pandas", "matplotlib", "numba")

#: Marker of a git working tree with uncommitted changes (as ``git describe --dirty``).
DIRTY = "-dirty"


# -- summary.csv -------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ConditionResults:
    """The result documents of one condition (parsed JSON files of
    ``results/conditions/<condition>/``).

    ``record``: ``ingest.json``; ``params``: ``params.json``; ``thresholds``: ``thresholds.json``
    (of the identified model); ``points``: ``points.json`` (its bifurcation diagram);
    ``experiment``: ``experiment_summary.json``; ``discrepancy``: ``discrepancy.json``, or None
    when the discrepancy stage is not computed.
    """

    record: Mapping[str, Any]
    params: Mapping[str, Any]
    thresholds: Mapping[str, Any]
    points: Mapping[str, Any]
    experiment: Mapping[str, Any]
    discrepancy: Mapping[str, Any] | None = None


def number_text(value: Any) -> str:
    """A cell of the summary: a number with 10 significant digits, ``""`` for absent."""
    if value is None:
        return ""
    if isinstance(value, bool):
        raise TypeError(f"not a number: {value!r}")
    x = float(value)
    if math.isnan(x):
        return ""
    return format(x, ".10g")


def _value(doc: Mapping[str, Any], *keys: str) -> Any:
    """``doc[k1][k2]...``; None where a level is missing or null."""
    for key in keys:
        if not isinstance(doc, Mapping) or doc.get(key) is None:
            return None
        doc = doc[key]
    return doc


def verdict_text(discrepancy: Mapping[str, Any] | None, source: str = "discrepancy.json") -> str:
    """The ``verdict`` cell: the labels of ``discrepancy["verdict"]`` joined; ``""`` for None."""
    if discrepancy is None:
        return ""
    labels = discrepancy.get("verdict")
    if isinstance(labels, str):
        labels = [labels]
    if not isinstance(labels, Sequence) or not labels or not all(
            isinstance(x, str) and x and VERDICT_SEPARATOR not in x for x in labels):
        raise ValueError(f"{source}: 'verdict' must be a non-empty list of labels (strings "
                         f"without {VERDICT_SEPARATOR!r}), got {labels!r}")
    return VERDICT_SEPARATOR.join(labels)


def summary_row(name: str, results: ConditionResults) -> dict[str, str]:
    """The summary cells of one condition (see the module's docstring), in column order."""
    record = results.record
    if not record.get("valid"):
        raise ValueError(f"condition {name}: ingest record is not valid; only valid conditions "
                         "have a summary row")
    info = record["info"]
    low, high = info["temperature_C"]
    row = {"data_checksum": str(record["checksum"]), "condition": name,
           "normal_force_N": number_text(info["normal_force_N"]),
           "temperature_low_C": number_text(low), "temperature_high_C": number_text(high)}
    failures: dict[str, str] = {}
    docs = {}
    for kind in ("params", "thresholds", "points", "experiment", "discrepancy"):
        doc = getattr(results, kind)
        failed = failure_of(doc) if doc is not None else None
        if failed is not None:
            failures.setdefault(str(failed.get("stage") or kind), str(failed["status"]))
            doc = {}
        docs[kind] = doc
    results = ConditionResults(record, docs["params"], docs["thresholds"], docs["points"],
                               docs["experiment"], results.discrepancy and docs["discrepancy"])
    for key, entry in results.params.get("parameters", {}).items():
        if isinstance(entry, Mapping) and entry.get("ci95") is not None:
            ci_low, ci_high = entry["ci95"]
            row[key] = number_text(entry["value"])
            row[f"{key}_ci95_low"] = number_text(ci_low)
            row[f"{key}_ci95_high"] = number_text(ci_high)
    nov = results.experiment.get("no_vibration_above") or {}
    row.update({
        "u_E_V": number_text(_value(results.thresholds, "u_E", "value")),
        "u_h1_V": number_text(_value(results.thresholds, "u_h1", "value")),
        "u_h2_V": number_text(_value(results.thresholds, "u_h2", "value")),
        "E_model_V": number_text(_value(results.points, "E", "u_c")),
        "E_experiment_V": number_text(nov.get("value")),
        "E_experiment_low_V": number_text(nov.get("lower_bound")),
        "E_experiment_high_V": number_text(nov.get("upper_bound")),
        "verdict": verdict_text(results.discrepancy or None,
                                f"results/conditions/{name}/discrepancy.json"),
        "failures": VERDICT_SEPARATOR.join(f"{k}: {v}" for k, v in failures.items()),
    })
    return row


def _sort_key(row: Mapping[str, str]) -> tuple:
    def num(text: str) -> float:
        return float(text) if text else math.inf

    return (num(row["normal_force_N"]), num(row["temperature_low_C"]),
            num(row["temperature_high_C"]), row["condition"])


def summary_frame(results: Mapping[str, ConditionResults]) -> pd.DataFrame:
    """``results/summary.csv`` as a frame of strings: one row per condition, sorted by normal
    force, temperature band and name; parameter columns in the order of ``params.json``, the
    union over the conditions (a cell a condition lacks is empty)."""
    rows = sorted((summary_row(name, r) for name, r in results.items()), key=_sort_key)
    middle = [c for row in rows for c in row if c not in LEADING_COLUMNS + TRAILING_COLUMNS]
    columns = [*LEADING_COLUMNS, *dict.fromkeys(middle), *TRAILING_COLUMNS]
    return pd.DataFrame(rows, columns=columns, dtype=object).fillna("").astype(str)


def write_summary(summary: pd.DataFrame, path: str | Path) -> Path:
    """Write the summary as CSV (strings as given, ``\\n`` line ends: byte-reproducible)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    summary.to_csv(path, index=False, lineterminator="\n")
    return path


def read_summary(path: str | Path) -> pd.DataFrame:
    """``summary.csv`` as written by :func:`write_summary` (every cell a string)."""
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _load_json(path: str | Path) -> Any:
    return json.loads(Path(path).read_text())


def read_json_by_condition(paths: Iterable[str | Path]) -> dict[str, Any]:
    """``{condition: parsed JSON}`` of files ``results/conditions/<condition>/<name>.json``."""
    return {Path(p).parent.name: _load_json(p) for p in paths}


def collect_results(records: Iterable[str | Path], params: Iterable[str | Path],
                    thresholds: Iterable[str | Path], points: Iterable[str | Path],
                    experiments: Iterable[str | Path],
                    discrepancies: Iterable[str | Path] = ()) -> dict[str, ConditionResults]:
    """Read the result files of the conditions, grouped by their folder's name.

    Every condition needs each of the first five files; ``discrepancies`` may be empty (the
    stage is not computed), else it too is needed for every condition.
    """
    read = read_json_by_condition
    docs = {"record": read(records), "params": read(params), "thresholds": read(thresholds),
            "points": read(points), "experiment": read(experiments)}
    found = read(discrepancies)
    names = list(docs["record"])
    for kind, by_name in (*docs.items(), *((("discrepancy", found),) if found else ())):
        if set(by_name) != set(names):
            raise ValueError(f"the {kind} files do not cover the same conditions as the ingest "
                             f"records: {sorted(by_name)} against {sorted(names)}")
    return {name: ConditionResults(**{kind: d[name] for kind, d in docs.items()},
                                   discrepancy=found.get(name)) for name in names}


# -- the history -------------------------------------------------------------------------------
class HistoryError(ValueError):
    """``summary_history.csv`` cannot be read. :attr:`problem` is the
    :class:`~stickslip.logs.Problem` (the file, the line, what is wrong and what to do)."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        super().__init__(str(problem))

    def __reduce__(self) -> tuple[Any, ...]:  # picklable despite the custom __init__
        return (self.__class__, (self.problem,))


#: What to do with a history that cannot be read (the pipeline never touches it then).
_HISTORY_FIX = ("repair it (restore it from a backup) or move it away, and a new history starts "
                "with the next run; until then nothing is appended to it")


def _empty_history() -> pd.DataFrame:
    return pd.DataFrame({c: pd.Series(dtype=object) for c in HISTORY_COLUMNS})


def read_history(path: str | Path) -> pd.DataFrame:
    """``summary_history.csv`` (empty, with its columns, when the file does not exist).

    Raises :class:`HistoryError`, naming the line and what to do, for a file that is not a
    history as :func:`append_history` writes it: not a regular file, empty (0 bytes), not
    UTF-8 text, another header, a line with another number of fields, an ``entry`` that is
    not a whole number >= 1, a last line without its line end.

    Why an error and not a repair: the history is the only copy of what earlier runs found
    (no rule can remake it), so the pipeline must never destroy or hide any of it. Dropping
    the bad lines would compare the next run with a partial history and append on top of a
    damaged file; starting a new history beside it would let the report claim "nothing to
    compare with" while the old one sits unread. So the file is left as it is, nothing is
    appended (:func:`append_history` reads it first), and the callers in the workflow log
    the error and still write ``summary.csv`` and the report's summary, which shows the
    problem (:func:`read_history_for_report`): the user decides.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        return _empty_history()

    def fail(where: str | None, what: str) -> HistoryError:
        return HistoryError(Problem(str(path), where, f"{what}; {_HISTORY_FIX}"))

    if not path.is_file():
        raise fail(None, "is not a regular file (a folder or a broken link?)")
    data = path.read_bytes()
    if not data:
        raise fail(None, "is empty (0 bytes), not a summary history (a history starts with "
                   f"the header {','.join(HISTORY_COLUMNS)})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise fail(f"line {line}", f"byte 0x{data[err.start]:02X} is not UTF-8 text: the file "
                   "is damaged (binary data?)") from None
    if not text.endswith("\n"):  # checked first: a truncated file is not "a short line"
        raise fail(f"line {text.count(chr(10)) + 1}", "the last line is incomplete (no line "
                   "end): the file was cut off")
    reader = csv.reader(io.StringIO(text))
    records: list[list[str]] = []
    bad: list[tuple[int, str]] = []
    try:
        header = next(reader, [])
        if tuple(header) != HISTORY_COLUMNS:
            raise fail("line 1", f"not a summary history: expected the columns "
                       f"{','.join(HISTORY_COLUMNS)}, found {cut(','.join(header))}")
        for record in reader:
            if not record:
                continue  # a blank line
            if len(record) != len(HISTORY_COLUMNS):
                bad.append((reader.line_num, f"has {len(record)} fields, expected "
                            f"{len(HISTORY_COLUMNS)} ({','.join(HISTORY_COLUMNS)})"))
            elif not re.fullmatch(r"[1-9][0-9]*", record[0]):
                bad.append((reader.line_num, f"entry {quote(record[0])} is not a whole "
                            "number >= 1"))
            else:
                records.append(record)
    except csv.Error as err:
        raise fail(f"line {reader.line_num}",
                   f"is not CSV ({cut(str(err), 200)}): the file is damaged") from None
    if bad:
        line, what = bad[0]
        more = f" ({len(bad)} such lines in all)" if len(bad) > 1 else ""
        raise fail(f"line {line}", what + more)
    history = pd.DataFrame(records, columns=list(HISTORY_COLUMNS), dtype=object)
    history["entry"] = history["entry"].astype(int)
    return history


def read_history_for_report(path: str | Path) -> tuple[pd.DataFrame, HistoryError | None]:
    """The history and None; or, when it cannot be read, an empty history and the error
    (for the report's summary, which is made either way and shows the problem)."""
    try:
        return read_history(path), None
    except HistoryError as err:
        return _empty_history(), err


def latest_rows(history: pd.DataFrame) -> dict[str, dict[str, str]]:
    """``{condition: {column: value}}`` of each condition's latest entry in the history."""
    out: dict[str, dict[str, str]] = {}
    if history.empty:
        return out
    last = history.groupby("condition")["entry"].transform("max")
    for name, rows in history[history["entry"] == last].groupby("condition", sort=False):
        out[str(name)] = dict(zip(rows["column"], rows["value"], strict=True))
    return out


def _csv_lines(rows: Iterable[Sequence[str]]) -> str:
    frame = pd.DataFrame(list(rows), columns=list(HISTORY_COLUMNS), dtype=object)
    return frame.to_csv(index=False, header=False, lineterminator="\n")


def append_history(summary: pd.DataFrame, path: str | Path,
                   now: datetime | None = None) -> int | None:
    """Append to the history the summary rows that differ from their condition's latest row.

    Returns the new entry's number, or None when nothing changed (nothing is written). The old
    bytes of the file are kept as they are; the new file replaces the old one atomically.
    ``now`` (default: the current UTC time) is the entry's ``recorded_at``.
    """
    path = Path(path)
    history = read_history(path)
    latest = latest_rows(history)
    changed = [row for row in summary.to_dict(orient="records")
               if latest.get(row["condition"]) != {k: str(v) for k, v in row.items()}]
    if not changed:
        return None
    entry = int(history["entry"].max()) + 1 if not history.empty else 1
    stamp = (now or datetime.now(UTC)).astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    lines = _csv_lines([str(entry), stamp, row["condition"], row["data_checksum"], column,
                        str(value)] for row in changed for column, value in row.items())
    old = path.read_bytes() if path.is_file() else b""  # complete lines (read_history)
    header = "" if old else ",".join(HISTORY_COLUMNS) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")  # open(): the umask's permissions
    with open(tmp, "wb") as handle:
        handle.write(old + (header + lines).encode())
    os.replace(tmp, path)
    return entry


def summary_number(text: Any) -> float | None:
    """A cell of ``summary.csv`` as a number; None for an empty, missing (NaN) or text cell."""
    if text is None or text == "" or (isinstance(text, float) and math.isnan(text)):
        return None
    try:
        return float(text)
    except ValueError:
        return None


#: Summary columns that hold text (a checksum of digits only is still not a number).
_TEXT_COLUMNS = frozenset({"data_checksum", "condition", "verdict"})


def changes_since_other_data(summary: pd.DataFrame, history: pd.DataFrame) -> pd.DataFrame:
    """What changed since the last run on different data, per condition.

    For each condition of ``summary``, the reference is its latest history entry whose
    ``data_checksum`` differs from the current one (conditions are paired by name); each
    column whose value differs is a row: condition, column, previous, current, change
    (current - previous, for numbers), entry, recorded_at and data_checksum of the reference.
    Conditions without such an entry have no rows.
    """
    rows = []
    for current in summary.to_dict(orient="records"):
        name = current["condition"]
        past = history[(history["condition"] == name)
                       & (history["data_checksum"] != current["data_checksum"])]
        if past.empty:
            continue
        entry = int(past["entry"].max())
        ref = past[past["entry"] == entry]
        previous = dict(zip(ref["column"], ref["value"], strict=True))
        for column in dict.fromkeys([*current, *previous]):
            if column in ("condition",):
                continue
            old, new = previous.get(column, ""), str(current.get(column, ""))
            if old == new:
                continue
            a, b = ((None, None) if column in _TEXT_COLUMNS
                    else (summary_number(old), summary_number(new)))
            rows.append({"condition": name, "column": column, "previous": old, "current": new,
                         "change": b - a if a is not None and b is not None else None,
                         "entry": entry, "recorded_at": ref["recorded_at"].iloc[0],
                         "previous_checksum": ref["data_checksum"].iloc[0]})
    return pd.DataFrame(rows, columns=["condition", "column", "previous", "current", "change",
                                       "entry", "recorded_at", "previous_checksum"])


# -- provenance --------------------------------------------------------------------------------
def file_checksums(paths: Iterable[str | Path]) -> pd.DataFrame:
    """file, size [bytes] and SHA-256 of each file, in the given order."""
    rows = []
    for p in paths:
        data = Path(p).read_bytes()
        rows.append({"file": str(p), "bytes": len(data),
                     "sha256": hashlib.sha256(data).hexdigest()})
    return pd.DataFrame(rows, columns=["file", "bytes", "sha256"])


def checksums_by_condition(files: Iterable[str | Path], folders: Mapping[str, str | Path]
                           ) -> dict[str, pd.DataFrame]:
    """:func:`file_checksums` of ``files`` grouped by condition, in the order of ``folders``
    (``{condition: its folder}``, e.g. the ``folder`` of the ingest records), files sorted;
    a file in none of the folders is an error."""
    groups: dict[str, list[Path]] = {name: [] for name in folders}
    for f in sorted(Path(p) for p in files):
        owner = [name for name, folder in folders.items() if f.is_relative_to(folder)]
        if not owner:
            raise ValueError(f"{f} is in none of the condition folders {dict(folders)}")
        groups[owner[0]].append(f)
    return {name: file_checksums(paths) for name, paths in groups.items()}


def git_commit(path: str | Path) -> str:
    """The commit checked out in the git working tree holding ``path``, with :data:`DIRTY`
    appended if tracked files have uncommitted changes; ``"unknown"`` outside git."""

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(path), *args], capture_output=True, text=True,
                              check=True, timeout=30).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + (DIRTY if dirty else "")


def software_versions(packages: Sequence[str] = SOFTWARE) -> dict[str, str]:
    """``{name: version}`` of Python and of ``packages`` (``"not installed"`` if missing)."""
    out = {"python": sys.version.split()[0]}
    for name in packages:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def _pattern_regex(pattern: str) -> tuple[str, re.Pattern[str], list[str]]:
    """Glob, regex and wildcard names of a path pattern with ``{wildcard}`` fields."""
    parts = re.split(r"\{([^{}]+)\}", pattern)
    names = [p.split(",")[0].strip() for p in parts[1::2]]
    glob_text = "".join(p if i % 2 == 0 else "*" for i, p in enumerate(parts))
    regex = "".join(re.escape(p) if i % 2 == 0 else "([^/]+)" for i, p in enumerate(parts))
    return glob_text, re.compile(regex + r"\Z"), names


def benchmark_files(pattern: str, known: Mapping[str, Sequence[str]] | None = None,
                    root: str | Path = ".") -> list[Path]:
    """The existing benchmark files of a rule's ``benchmark:`` pattern under ``root``, sorted;
    a file whose wildcard values are not all in ``known[wildcard]`` (where given) is left out
    (a stale file of a condition no longer in the data, say)."""
    known = known or {}
    glob_text, regex, names = _pattern_regex(pattern)
    found = []
    for text in sorted(glob(glob_text, root_dir=root)):
        match = regex.match(Path(text).as_posix())
        if match is None:
            continue
        values = dict(zip(names, match.groups(), strict=True))
        if all(v in known[n] for n, v in values.items() if n in known):
            found.append(Path(root, text))
    return found


def stage_times(patterns: Mapping[str, str], stages: Mapping[str, str],
                known: Mapping[str, Sequence[str]] | None = None,
                root: str | Path = ".") -> pd.DataFrame:
    """Time per stage from the ``benchmark:`` files (Snakemake's TSV: ``s``, ``cpu_time``,
    ``max_rss``; a file of several repeats counts its mean).

    ``patterns`` maps rule names to their benchmark patterns, ``stages`` rule names to their
    stage (the ``.smk`` file). One row per rule with at least one file: stage, rule, jobs,
    wall time [s] (the sum over the jobs), CPU time [s], largest max RSS [MB]; in the order of
    ``patterns``.
    """
    rows = []
    for rule, pattern in patterns.items():
        files = benchmark_files(pattern, known, root)
        if not files:
            continue
        tables = [pd.read_csv(f, sep="\t") for f in files]
        means = pd.DataFrame([t.apply(pd.to_numeric, errors="coerce").mean() for t in tables])
        rows.append({"stage": stages.get(rule, ""), "rule": rule, "jobs": len(files),
                     "wall time [s]": float(means["s"].sum()),
                     "CPU time [s]": float(means["cpu_time"].sum())
                     if "cpu_time" in means else None,
                     "max RSS [MB]": float(means["max_rss"].max())
                     if "max_rss" in means else None})
    return pd.DataFrame(rows, columns=["stage", "rule", "jobs", "wall time [s]", "CPU time [s]",
                                       "max RSS [MB]"])
