"""``runs.csv``, the manifest of a condition's runs: each row read and checked
(:func:`read_manifest`, giving :class:`ManifestRow`), and the logs in the folder it does not list
(:func:`unlisted_files`)."""

from __future__ import annotations

import csv
import io
import math
import re
from collections import Counter
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path, PurePosixPath

from .files import read_folder_file
from .messages import Collector, cut, g6, names_text, quote, separator_hint
from .settings import LoaderSettings
from .vocabulary import MANIFEST_COLUMNS, MANIFEST_FILE, PURPOSES, STARTS, is_log_name

__all__ = ["ManifestRow", "read_manifest", "unlisted_files"]


# -- runs.csv ------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ManifestRow:
    """A row of runs.csv; ``valid`` is False when any of its fields was rejected."""

    row: int
    run: str
    file: str | None  # normalised, None when the entry itself is unusable
    purpose: str
    u_c: float | None
    start: str
    started_at: str | None
    extra: dict[str, str]
    valid: bool


def _normalise_file(entry: str) -> tuple[str | None, str | None]:
    """(normalised relative path, problem)."""
    if not entry:
        return None, "file is empty; expected the log's name, e.g. run01.csv.gz"
    if "\\" in entry:
        return None, f"file {quote(entry)} contains '\\'; use '/' to separate folders"
    p = PurePosixPath(entry)
    if p.is_absolute() or ".." in p.parts:
        return (
            None,
            f"file {quote(entry)} must be a path inside the condition folder (no '/' at "
            "the start, no '..')",
        )
    norm = p.as_posix()
    if not is_log_name(norm):
        return None, f"file {quote(entry)} must end in .csv or .csv.gz"
    if norm == MANIFEST_FILE:
        return None, f"file must not be {MANIFEST_FILE} itself"
    return norm, None


#: Control characters (other than tab) have no place in a field of runs.csv.
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def read_manifest(
    folder: Path, root: Path, s: LoaderSettings, out: Collector
) -> list[ManifestRow] | None:
    path = folder / MANIFEST_FILE
    text = read_folder_file(
        folder, root, MANIFEST_FILE,
        f"columns {','.join(MANIFEST_COLUMNS)} (one row per run, in recorded order)", s, out,
    )
    if text is None:
        return None
    reader = csv.reader(io.StringIO(text))
    try:
        lines = [r for r in reader if any(cell.strip() for cell in r)]
    except csv.Error as err:
        out.add(
            path,
            f"line {reader.line_num}",
            f"cannot be read as CSV ({cut(str(err), 200)}); expected one run per line, "
            "fields separated by ','",
        )
        return None
    if not lines:
        out.add(
            path,
            None,
            f"is empty; expected a header {','.join(MANIFEST_COLUMNS)} and one row per run",
        )
        return None
    header = [h.strip() for h in lines[0]]
    missing = [c for c in MANIFEST_COLUMNS if c not in header]
    if missing:
        out.add(
            path,
            "header",
            f"missing column(s) {', '.join(missing)}; found {names_text(header)}; expected "
            f"{','.join(MANIFEST_COLUMNS)}[,started_at]{separator_hint(header)}",
        )
        return None
    dup = sorted(h for h, n in Counter(header).items() if n > 1)
    if dup:
        out.add(path, "header", f"duplicate column(s) {', '.join(dup)}")
        return None
    if len(lines) == 1:
        out.add(path, None, "lists no runs; expected one row per run after the header")
        return None

    rows: list[ManifestRow] = []
    seen_run: dict[str, int] = {}
    seen_file: dict[str, int] = {}
    previous_time: tuple[int, datetime] | None = None
    u_lo, u_hi = s.u_range
    for i, cells in enumerate(lines[1:], start=1):
        where = f"row {i}"
        n_before = len(out.problems)
        if len(cells) != len(header):
            out.add(path, where, f"has {len(cells)} fields but the header has {len(header)}")
            rows.append(ManifestRow(i, "", None, "", None, "", None, {}, False))
            continue
        rec = {h: c.strip() for h, c in zip(header, cells, strict=True)}
        control = [h for h, c in rec.items() if _CONTROL.search(c)]
        if control:
            out.add(
                path,
                where,
                f"control characters (e.g. NUL bytes) in {', '.join(map(repr, control))}; "
                "expected plain text: the file may be damaged",
            )
            rows.append(ManifestRow(i, "", None, "", None, "", None, {}, False))
            continue
        run_id, purpose, start = rec["run"], rec["purpose"], rec["start"]
        if not run_id:
            out.add(path, where, "run is empty; expected a unique run id, e.g. r01")
        elif run_id in seen_run:
            out.add(
                path,
                where,
                f"duplicate run id {quote(run_id)} (already used in row "
                f"{seen_run[run_id]}); run ids must be unique",
            )
        else:
            seen_run[run_id] = i
        file, file_problem = _normalise_file(rec["file"])
        if file_problem:
            out.add(path, where, file_problem)
        elif file in seen_file:
            out.add(
                path,
                where,
                f"duplicate file {quote(file)} (already listed in row "
                f"{seen_file[file]}); each log belongs to one run",
            )
            file = None
        else:
            seen_file[file] = i
        if purpose not in PURPOSES:
            out.add(
                path,
                where,
                f"unknown purpose {quote(purpose)}; expected one of {', '.join(PURPOSES)}",
            )
        if start not in STARTS:
            out.add(
                path, where, f"unknown start {quote(start)}; expected one of {', '.join(STARTS)}"
            )
        u_c: float | None = None
        if purpose == "steady_state":
            if not rec["u_c"]:
                out.add(
                    path,
                    where,
                    "steady_state run without u_c; expected its final constant voltage in V",
                )
            else:
                try:
                    u_c = float(rec["u_c"])
                except ValueError:
                    out.add(
                        path,
                        where,
                        f"u_c {quote(rec['u_c'])} is not a number; expected the "
                        "final constant voltage in V",
                    )
                else:
                    if not math.isfinite(u_c):
                        out.add(
                            path, where, f"u_c is {quote(rec['u_c'])}; expected a finite voltage"
                        )
                    elif not u_lo <= u_c <= u_hi:
                        out.add(
                            path,
                            where,
                            f"u_c = {g6(u_c)} V is outside the amplifier's "
                            f"range u_range = [{g6(u_lo)}, {g6(u_hi)}] V",
                        )
        elif purpose == "identification" and rec["u_c"]:
            out.add(
                path,
                where,
                f"identification run with u_c = {quote(rec['u_c'])}; leave u_c "
                "empty for identification runs (their voltage varies)",
            )
        started_at = rec.get("started_at") or None
        if started_at is not None:
            try:
                stamp = datetime.fromisoformat(started_at)
            except ValueError:
                out.add(
                    path,
                    where,
                    f"started_at {quote(started_at)} is not an ISO 8601 time; "
                    "expected e.g. 2006-03-14T10:22:05 (or leave it empty)",
                )
            else:
                if previous_time is not None:
                    try:
                        earlier = stamp < previous_time[1]
                    except TypeError:
                        out.add(
                            path,
                            where,
                            "started_at mixes times with and without a "
                            "time zone; use one convention for the whole file",
                        )
                        earlier = False
                    if earlier:
                        out.add(
                            path,
                            where,
                            f"started_at {cut(started_at)} is earlier than in row "
                            f"{previous_time[0]}; rows must be in the order in which the "
                            "runs were recorded",
                        )
                previous_time = (i, stamp)
        extra = {h: v for h, v in rec.items() if h not in (*MANIFEST_COLUMNS, "started_at")}
        valid = len(out.problems) == n_before
        rows.append(ManifestRow(i, run_id, file, purpose, u_c, start, started_at, extra, valid))
    return rows


def unlisted_files(folder: Path, listed: set[str]) -> list[str]:
    found = []
    for p in folder.rglob("*"):
        rel = p.relative_to(folder)
        if any(part.startswith(".") for part in rel.parts) or not p.is_file():
            continue
        name = rel.as_posix()
        if name == MANIFEST_FILE or not is_log_name(name):
            continue
        if name not in listed:
            found.append(name)
    return sorted(found)
