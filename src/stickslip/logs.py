"""Measured logs of the drill-string set-up: the on-disk format, its loader and its writers.

One *condition* (a normal force at the brake, a temperature band, a lubricant; Mihajlovic et
al. 2006, sections 2 and 5.2) is one folder ``data/raw/<condition>/`` holding

- ``condition.yaml``: ``id``, ``normal_force_N``, ``temperature_C: [low, high]``,
  ``lubricant``, ``known`` (parameters fixed by other means, e.g. ``k_m``), optional ``notes``;
- ``runs.csv``: one row per run, in the order in which the runs were recorded, with columns
  ``run, file, purpose, u_c, start`` (and optionally ``started_at``);
- one CSV file per run (``.csv`` or ``.csv.gz``) with columns ``t`` [s], ``u`` [V],
  ``theta_u`` [rad], ``theta_l`` [rad].

The user-facing description is ``docs/data-format.md``; this module is its executable form.

:func:`load_condition` validates *everything* before anything is computed, collects every
problem it finds in a condition and raises one :class:`LogFormatError` listing them all
(numbered, each naming the file, the row / ``t`` value / key, what is wrong and what is
expected), so that a user can fix a folder in one pass. Thresholds of the plausibility checks
(gaps, wrapped angles, degrees, the final voltage, minimum length, the largest file, links out
of the folder) are fields of :class:`LoaderSettings`, so that the workflow's config can pass
them as one mapping. Whatever a file holds, the loader does not crash and its messages stay
readable: every number through :func:`g6` (six significant digits), every quoted value through
:func:`quote` (cut after 60 characters).

:func:`write_run_csv` and :func:`write_condition` write the format with deterministic bytes
(fixed float formatting; gzip with ``mtime=0`` and no file name in the header), so a virtual
set-up can produce data that the loader reads back.
"""

from __future__ import annotations

import csv
import dataclasses
import gzip
import io
import math
import os
import re
import zlib
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from decimal import Decimal
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
import yaml
from scipy.ndimage import median_filter

from stickslip.model import UNITS
from stickslip.signals import encoder_quantum, increments

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "CONDITION_FILE",
    "LOG_COLUMNS",
    "MANIFEST_COLUMNS",
    "MANIFEST_FILE",
    "PURPOSES",
    "STARTS",
    "Condition",
    "ConditionInfo",
    "LoaderSettings",
    "LogFormatError",
    "Problem",
    "Run",
    "discover_conditions",
    "load_condition",
    "write_condition",
    "write_run_csv",
]

CONDITION_FILE = "condition.yaml"
MANIFEST_FILE = "runs.csv"
#: Required columns of ``runs.csv``; ``started_at`` is optional, further columns are kept.
MANIFEST_COLUMNS: tuple[str, ...] = ("run", "file", "purpose", "u_c", "start")
#: Required columns of a run's log; further numeric columns are kept in ``Run.channels``.
LOG_COLUMNS: tuple[str, ...] = ("t", "u", "theta_u", "theta_l")
PURPOSES: tuple[str, ...] = ("identification", "steady_state")
STARTS: tuple[str, ...] = ("rest", "spun_up")
LOG_SUFFIXES: tuple[str, ...] = (".csv", ".csv.gz")
REQUIRED_KEYS: tuple[str, ...] = ("id", "normal_force_N", "temperature_C", "lubricant", "known")

#: Parameters of ``known`` that do not carry the common torque/inertia scale (eq. 1 is
#: invariant under multiplying all torques and inertias by one factor; these two are not).
_SCALE_FREE = frozenset({"omega_sl", "delta_sl"})
#: ``known`` parameters that must be > 0 (as in :class:`stickslip.model.Parameters`).
_POSITIVE = frozenset({"J_u", "J_A", "k_theta", "k_m", "omega_sl", "delta_sl"})
_ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_MAX_LISTED = 5  # rows quoted per problem before "... and N more"
_TWO_PI = 2.0 * math.pi
#: Largest deviation of an increment from a whole number of quanta, in quanta (degree check).
_QUANTUM_TOLERANCE = 5e-4
#: Samples in the running median of u used to recognise a spin-up (odd).
_SPIN_UP_MEDIAN = 11


# -- errors --------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Problem:
    """One problem found in a condition folder.

    ``file`` is the offending file's path, ``where`` the row (``"row 3"``, ``"row 17
    (t=0.016 s)"``), key (``"key 'id'"``) or column, or ``None`` for the file as a whole;
    ``what`` says what is wrong and what is expected.
    """

    file: str
    where: str | None
    what: str

    def __str__(self) -> str:
        return (
            f"{self.file}: {self.where}: {self.what}" if self.where else f"{self.file}: {self.what}"
        )


class LogFormatError(ValueError):
    """A condition folder does not follow the format (see ``docs/data-format.md``).

    The message lists every problem found, numbered; :attr:`problems` holds them as
    :class:`Problem` objects and :attr:`folder` the condition folder.
    """

    def __init__(self, folder: str | Path, problems: Iterable[Problem]) -> None:
        self.folder = str(folder)
        self.problems: tuple[Problem, ...] = tuple(problems)
        n = len(self.problems)
        lines = [
            f"condition folder {self.folder!r} does not follow the data format: {n} "
            f"problem{'s' if n != 1 else ''} (fix all, then rerun):"
        ]
        lines += [f"  {i}. {p}" for i, p in enumerate(self.problems, start=1)]
        lines.append("The format is described in docs/data-format.md.")
        super().__init__("\n".join(lines))

    def __reduce__(self) -> tuple[Any, ...]:  # keep picklable despite the custom __init__
        return (self.__class__, (self.folder, self.problems))


# -- settings ------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class LoaderSettings:
    """Thresholds of the loader's checks (one mapping in config: ``LoaderSettings.from_mapping``).

    Attributes
    ----------
    u_range : tuple of float
        ``(u_min, u_max)`` [V], the amplifier's input range; every ``u`` sample and every
        ``u_c`` must lie inside (inclusive). Required: it belongs to the set-up, not the format.
    gap_factor : float
        A sampling interval longer than ``gap_factor`` times the run's median interval is a gap
        (lost samples) [-]. Default 5: jitter and single dropped samples (2x) pass, a stall of
        the logger does not.
    min_duration_s : float
        Shortest accepted run [s] (``t[-1] - t[0]``). Default 1 s: catches empty and truncated
        files; a steady state needs far more, which is the analysis's business.
    min_samples : int
        Fewest accepted samples in a run. Default 100.
    u_c_tolerance : float
        Largest accepted difference [V] between a steady_state run's final voltage (median of
        ``u`` over the last ``final_fraction`` of its duration) and its ``u_c`` in
        ``runs.csv``; also the margin above ``|u_c|`` that counts as a spin-up voltage.
        Default 0.02 V: ``u`` is the commanded input, so it is exact up to DAC quantisation
        (12 bit over +-10 V is 5 mV) and formatting.
    final_fraction : float
        Fraction (0, 1] of a run's duration, at its end, over which the final voltage is taken.
    omega_max_plausible : float
        Largest plausible angular speed [rad/s] of either disc. Default 100 rad/s, about three
        times the fastest legitimate runs (~30 rad/s); angles in degrees exceed it as soon as
        the disc turns faster than 100 * pi/180 = 1.75 rad/s.
    speed_window_s : float
        Window [s] over which speeds are estimated for the degrees check (at least one sample
        interval). Default 0.02 s: a 1000 counts/rev encoder then adds at most
        2 pi/1000/0.02 = 0.3 rad/s of quantisation error, at any sample rate.
    check_degree_quantum : bool
        Also flag angles whose increments are multiples of 360/N degrees for an integer N while
        2 pi/N is not a whole number of counts (see ``docs/data-format.md``).
    max_file_mb : float
        Largest size [MB, 10^6 bytes] of a file of the condition folder as read: a log after
        decompression (a ``.gz`` file is read only up to the limit, never whole), a plain log,
        ``runs.csv`` or ``condition.yaml`` as stored. Default 200 MB, about four million
        samples of four columns (over a hundred times the shipped logs): the loader holds every
        log of a condition in memory at once, so a small ``.gz`` that expands to gigabytes is
        rejected before it is read, with this key to raise for logs that really are that long.
    allow_external_links : bool
        Accept files of the condition folder that are symbolic links resolving outside it
        (``condition.yaml``, ``runs.csv``, logs, or a linked sub-folder). Default false: such a
        file is not part of the folder that the checksum, the reruns and the read-only promise
        cover, and a link into another condition's folder counts one measurement in two
        conditions. Linking the whole condition folder (``data/raw/<id> -> elsewhere/<id>``)
        is always accepted. Set true for a store whose files are links to immutable content
        (a git-annex or DataLad dataset).
    """

    u_range: tuple[float, float]
    gap_factor: float = 5.0
    min_duration_s: float = 1.0
    min_samples: int = 100
    u_c_tolerance: float = 0.02
    final_fraction: float = 0.1
    omega_max_plausible: float = 100.0
    speed_window_s: float = 0.02
    check_degree_quantum: bool = True
    max_file_mb: float = 200.0
    allow_external_links: bool = False

    def __post_init__(self) -> None:
        try:
            lo, hi = (float(v) for v in self.u_range)
        except (TypeError, ValueError):
            raise ValueError(
                f"loader setting 'u_range' must be a pair [u_min, u_max] in V, got {self.u_range!r}"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"loader setting 'u_range' must be finite with u_min < u_max, got [{lo}, {hi}]"
            )
        object.__setattr__(self, "u_range", (lo, hi))
        checks = {
            "gap_factor": (self.gap_factor, 1.0, "> 1"),
            "min_duration_s": (self.min_duration_s, 0.0, ">= 0"),
            "u_c_tolerance": (self.u_c_tolerance, 0.0, ">= 0"),
            "omega_max_plausible": (self.omega_max_plausible, 0.0, "> 0"),
            "speed_window_s": (self.speed_window_s, 0.0, "> 0"),
            "max_file_mb": (self.max_file_mb, 0.0, "> 0"),
        }
        for key, (value, bound, rule) in checks.items():
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = ok and math.isfinite(value)
            ok = ok and (value >= bound if rule == ">= 0" else value > bound)
            if not ok:
                raise ValueError(f"loader setting {key!r} must be a number {rule}, got {value!r}")
        if not (isinstance(self.min_samples, int) and self.min_samples >= 2):
            raise ValueError(
                f"loader setting 'min_samples' must be an integer >= 2, got {self.min_samples!r}"
            )
        if not (isinstance(self.final_fraction, int | float) and 0 < self.final_fraction <= 1):
            raise ValueError(
                f"loader setting 'final_fraction' must be in (0, 1], got {self.final_fraction!r}"
            )
        for key in ("check_degree_quantum", "allow_external_links"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(
                    f"loader setting {key!r} must be true or false, got {getattr(self, key)!r}"
                )

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any]) -> LoaderSettings:
        """Build from a config mapping; unknown keys are an error (a typo would be ignored)."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(mapping) - set(names))
        if unknown:
            raise ValueError(f"unknown loader setting(s) {unknown}; expected names: {names}")
        if "u_range" not in mapping:
            raise ValueError("loader settings lack 'u_range' ([u_min, u_max] of the amplifier, V)")
        return cls(**dict(mapping))

    def to_dict(self) -> dict[str, Any]:
        """Plain values (``u_range`` as a list), e.g. for Snakemake ``params``."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["u_range"] = list(self.u_range)
        return out


# -- the loaded objects --------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ConditionInfo:
    """Metadata of one condition, from ``condition.yaml``.

    Attributes
    ----------
    id : str
        The condition's name; equals its folder's name.
    normal_force_N : float
        Normal force applied at the brake [N] (> 0).
    temperature_C : tuple of float
        Laboratory temperature band ``(low, high)`` [degC], ``low <= high``.
    lubricant : str
        E.g. ``"ondina oil 68"``; ``"none"`` for a dry contact.
    known : dict of str to float
        Model parameters fixed by other means, in the units of :data:`stickslip.model.UNITS`
        (e.g. ``{"k_m": 4.3228}`` from the motor's datasheet). Motion data determine torques
        and inertias only up to one common factor, so at least one scale-carrying parameter.
    notes : str
        Free text.
    path : pathlib.Path or None
        The condition folder it was read from (None when built in memory).
    extra : dict
        Further keys of ``condition.yaml``, unchanged.
    """

    id: str
    normal_force_N: float
    temperature_C: tuple[float, float]
    lubricant: str
    known: dict[str, float]
    notes: str = ""
    path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def _frozen_array(values: npt.ArrayLike, name: str) -> FloatArray:
    arr = np.array(values, dtype=np.float64, copy=True)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, slots=True, eq=False)
class Run:
    """One recorded run: its row of ``runs.csv`` and its samples (read-only arrays).

    Attributes
    ----------
    run : str
        Run id (unique within the condition).
    file : str
        Path of the log relative to the condition folder, ``/``-separated.
    purpose : {"identification", "steady_state"}
    start : {"rest", "spun_up"}
        Initial state: from rest, or after a spin-up at a high voltage recorded in the log.
    t, u, theta_u, theta_l : numpy.ndarray
        Time [s], input voltage [V], upper- and lower-disc angles [rad] (continuous).
    u_c : float or None
        Final constant voltage [V] of a steady_state run; None for identification runs.
    order : int
        Position in the recorded order, 1-based (= the data row of ``runs.csv``); 0 when the
        run was built in memory and not read from a folder.
    started_at : str or None
        ISO 8601 clock time of the start, when known.
    channels : dict of str to numpy.ndarray
        Further numeric columns of the log (e.g. a measured oil temperature), unvalidated.
    extra : dict of str to str
        Further columns of ``runs.csv``.
    path : pathlib.Path or None
        The log file it was read from.

    Notes
    -----
    Compared by identity (``eq=False``): runs hold arrays.
    """

    run: str
    file: str
    purpose: str
    start: str
    t: FloatArray
    u: FloatArray
    theta_u: FloatArray
    theta_l: FloatArray
    u_c: float | None = None
    order: int = 0
    started_at: str | None = None
    channels: dict[str, FloatArray] = field(default_factory=dict)
    extra: dict[str, str] = field(default_factory=dict)
    path: Path | None = None

    def __post_init__(self) -> None:
        if self.purpose not in PURPOSES:
            raise ValueError(
                f"run {self.run!r}: purpose must be one of {PURPOSES}, got {self.purpose!r}"
            )
        if self.start not in STARTS:
            raise ValueError(f"run {self.run!r}: start must be one of {STARTS}, got {self.start!r}")
        if (self.purpose == "steady_state") != (self.u_c is not None):
            raise ValueError(
                f"run {self.run!r}: u_c is required for steady_state runs and must be None for "
                f"identification runs (purpose={self.purpose!r}, u_c={self.u_c!r})"
            )
        if self.u_c is not None:
            object.__setattr__(self, "u_c", float(self.u_c))
        n = None
        for name in LOG_COLUMNS:
            arr = _frozen_array(getattr(self, name), name)
            if n is not None and arr.size != n:
                raise ValueError(
                    f"run {self.run!r}: t, u, theta_u, theta_l must have equal lengths, got "
                    f"{[np.size(getattr(self, c)) for c in LOG_COLUMNS]}"
                )
            n = arr.size
            object.__setattr__(self, name, arr)
        channels = {}
        for name, values in self.channels.items():
            arr = _frozen_array(values, name)
            if arr.size != n:
                raise ValueError(
                    f"run {self.run!r}: channel {name!r} has {arr.size} samples, not {n}"
                )
            channels[str(name)] = arr
        object.__setattr__(self, "channels", channels)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def sample_rate(self) -> float:
        """``1 / median(diff(t))`` [Hz] (robust to jitter and single dropped samples)."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass(frozen=True, slots=True, eq=False)
class Condition:
    """A validated condition: metadata and runs in recorded order (``runs.csv`` row order)."""

    info: ConditionInfo
    runs: tuple[Run, ...]

    @property
    def id(self) -> str:
        return self.info.id

    @property
    def steady_state_runs(self) -> tuple[Run, ...]:
        """The steady_state runs, in recorded order."""
        return tuple(r for r in self.runs if r.purpose == "steady_state")

    @property
    def identification_runs(self) -> tuple[Run, ...]:
        """The identification runs, in recorded order."""
        return tuple(r for r in self.runs if r.purpose == "identification")

    def get(self, run_id: str) -> Run:
        """The run with id ``run_id``."""
        for r in self.runs:
            if r.run == run_id:
                return r
        raise KeyError(
            f"condition {self.id!r} has no run {run_id!r}; runs: {[r.run for r in self.runs]}"
        )

    def summary(self) -> pd.DataFrame:
        """One row per run in recorded order: run, purpose, u_c [V] (NaN for identification),
        start, duration_s, sample_rate_Hz, n_samples."""
        return pd.DataFrame(
            {
                "run": [r.run for r in self.runs],
                "purpose": [r.purpose for r in self.runs],
                "u_c": np.array([np.nan if r.u_c is None else r.u_c for r in self.runs], float),
                "start": [r.start for r in self.runs],
                "duration_s": np.array([r.duration for r in self.runs], float),
                "sample_rate_Hz": np.array([r.sample_rate for r in self.runs], float),
                "n_samples": np.array([r.n_samples for r in self.runs], dtype=np.int64),
            }
        )


# -- discovery -----------------------------------------------------------------------------------
def discover_conditions(raw_dir: str | Path) -> list[str]:
    """Names of the sub-folders of ``raw_dir`` holding a ``condition.yaml`` or ``runs.csv``.

    Sorted; hidden folders (``.name``) are skipped. A folder holding only one of the two files
    is listed on purpose, so that :func:`load_condition` reports the missing one instead of the
    condition silently vanishing from the pipeline; so is a broken symbolic link (a linked
    condition folder that was moved).
    """
    raw = Path(raw_dir)
    if not raw.is_dir():
        raise FileNotFoundError(
            f"raw data folder {str(raw)!r} does not exist; expected a folder with one "
            "sub-folder per condition (see docs/data-format.md)"
        )
    return sorted(
        p.name
        for p in raw.iterdir()
        if not p.name.startswith(".")
        and (
            (p.is_dir() and ((p / CONDITION_FILE).is_file() or (p / MANIFEST_FILE).is_file()))
            or (p.is_symlink() and not p.exists())
        )
    )


# -- helpers for messages ------------------------------------------------------------------------
#: Characters of a value from the user's files quoted in a message before it is cut.
_QUOTE_LIMIT = 60
#: Column names quoted in a message before "... (N columns)".
_NAMES_LIMIT = 12


def g6(x: float, signed: bool = False) -> str:
    """Every number in a message (the loader's and the config's): 6 significant
    digits (``%.6g``), of any size (an integer beyond the float range, as YAML reads a 400-digit
    number, gives ``1e+400``)."""
    spec = "+.6g" if signed else ".6g"
    try:
        return format(x, spec)
    except OverflowError:
        return format(Decimal(x).normalize(), spec)


def quote(value: Any) -> str:
    """A value read from a user's file (or a result file), for a message: numbers by
    :func:`g6`, text quoted and cut after :data:`_QUOTE_LIMIT` characters, ``None`` (an empty
    YAML key) said so."""
    if value is None:
        return "nothing (the value is empty)"
    if isinstance(value, bool):
        return repr(value)
    if isinstance(value, int | float):
        return g6(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(quote(v) for v in value[:_NAMES_LIMIT]) + (
            ", ...]" if len(value) > _NAMES_LIMIT else "]")
    if isinstance(value, dict):
        items = list(value.items())
        return "{" + ", ".join(f"{quote(k)}: {quote(v)}" for k, v in items[:_NAMES_LIMIT]) + (
            ", ...}" if len(items) > _NAMES_LIMIT else "}")
    text = value if isinstance(value, str) else str(value)
    if len(text) <= _QUOTE_LIMIT:
        return repr(text)
    return f"{text[:_QUOTE_LIMIT]!r}... ({len(text)} characters)"


def cut(text: str, limit: int = _QUOTE_LIMIT) -> str:
    """Unquoted text for a message (a column name, an error of a parser), cut after ``limit``
    characters."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _separator_hint(names: Sequence[str]) -> str:
    """A hint when a header's first field holds another separator than ','."""
    first = names[0] if names else ""
    if ";" in first:
        return " (the file seems to use ';' as separator; use ',')"
    if "\t" in first:
        return " (the file seems to use tabs as separator; use ',')"
    return ""


def _names_text(names: Sequence[str]) -> str:
    """Column names found in a header, for a message (each cut, at most _NAMES_LIMIT)."""
    text = ", ".join(cut(n) for n in names[:_NAMES_LIMIT])
    return text + (f", ... ({len(names)} columns)" if len(names) > _NAMES_LIMIT else "")


def _rows_text(rows: Sequence[int], label: Sequence[str] | None = None) -> str:
    """``"rows 3 (label), 7 (label)"``: at most _MAX_LISTED rows (and labels), then
    ``"... and N more"``."""
    shown = [f"{r}" + (f" ({label[i]})" if label else "") for i, r in enumerate(rows[:_MAX_LISTED])]
    text = ("row " if len(rows) == 1 else "rows ") + ", ".join(shown)
    if len(rows) > _MAX_LISTED:
        text += f" ... and {len(rows) - _MAX_LISTED} more"
    return text


class _Collector:
    def __init__(self) -> None:
        self.problems: list[Problem] = []

    def add(self, file: str | Path, where: str | None, what: str) -> None:
        self.problems.append(Problem(str(file), where, what))


# -- the files of a condition folder -------------------------------------------------------------
def _is_log_name(name: str) -> bool:
    """A log's name: ends in .csv or .csv.gz, in any case (Windows loggers write .CSV)."""
    return name.lower().endswith(LOG_SUFFIXES)


def _is_gzip_name(name: str) -> bool:
    return name.lower().endswith(".gz")


#: How :func:`_locate` starts to say that a file is missing.
_MISSING = "does not exist"
_LINK_FIX = (
    "copy the file into the folder (cp --dereference), or link the whole condition folder "
    "instead (data/raw/<condition> -> elsewhere/<condition> is accepted), or set "
    "loader.allow_external_links: true if the target never changes (a git-annex or DataLad "
    "dataset)"
)


def _locate(folder: Path, root: Path, rel: str, s: LoaderSettings) -> tuple[str, str] | None:
    """``None`` when ``folder/rel`` is a regular file inside the condition folder, else
    ``(what is wrong, what to do)``.

    ``root`` is the resolved condition folder. Names must match in case on every file system
    (so that a folder that loads on macOS loads on Linux): each component of ``rel`` is looked
    up in its parent's listing. A file that resolves outside ``root`` (a symbolic link, or one
    inside a linked sub-folder) is refused unless ``allow_external_links``.
    """
    parent = folder
    for part in PurePosixPath(rel).parts:
        try:
            names = os.listdir(parent)
        except OSError:
            names = []
        if part not in names:
            same = [n for n in names if n.lower() == part.lower()]
            if same and (parent / part).exists():  # a case-insensitive file system
                return (
                    f"is named {same[0]!r} on disk, not {part!r}",
                    "names are case-sensitive (as on Linux): write the name as on disk, or "
                    "rename the file",
                )
            hint = f" ({same[0]!r} does: the case differs)" if same else ""
            return f"{_MISSING}{hint}", "expected the file at this path"
        parent = parent / part
    path = folder / rel
    if path.is_symlink() and not path.exists():
        return (
            f"is a symbolic link to {os.readlink(path)!r}, which does not exist",
            "expected the file at this path (repair or replace the link)",
        )
    if path.is_dir():
        return "is a folder, not a file", "expected the file at this path"
    if not path.is_file():
        return "is not a regular file (a pipe, socket or device)", "expected a file"
    real = path.resolve()
    if not s.allow_external_links and not real.is_relative_to(root):
        return (
            f"resolves to {str(real)!r}, outside the condition folder {str(root)!r} (a "
            "symbolic link): its data would be outside what the folder's checksum and the "
            "reruns follow, and a link into another condition counts one measurement twice",
            _LINK_FIX,
        )
    return None


class _TooLarge(Exception):
    """A file beyond ``max_file_mb``; ``size`` is its size on disk [bytes]."""

    def __init__(self, size: int, compressed: bool) -> None:
        super().__init__(size)
        self.size = size
        self.compressed = compressed

    def what(self, s: LoaderSettings) -> str:
        limit = f"max_file_mb = {g6(s.max_file_mb)} MB"
        if self.compressed:
            size = f"decompresses to more than {limit} (it is {g6(self.size / 1e6)} MB as .gz)"
        else:
            size = f"is {g6(self.size / 1e6)} MB, more than {limit}"
        return (
            f"{size}; raise loader.max_file_mb in the config if the file really is that large "
            "(the ingest job holds all logs of a condition in memory), or split the log into runs"
        )


def _read_text(path: Path, shown: str, s: LoaderSettings, out: _Collector) -> str | None:
    """A file's text (:func:`_read_bytes`, :func:`_decode`), or None with the problem added."""
    try:
        data = _read_bytes(path, s)
    except _TooLarge as err:
        out.add(shown, None, err.what(s))
        return None
    except (OSError, EOFError, zlib.error) as err:
        what = f"cannot be read: {cut(str(err).strip(), 200)}"
        if _is_gzip_name(path.name):
            what = (
                f"cannot be read as CSV (gzip): {cut(str(err).strip() or 'truncated', 200)}; "
                "expected a gzip-compressed CSV file (compress it again, or drop .gz from the "
                "name of a plain text file)"
            )
        out.add(shown, None, what)
        return None
    return _decode(data, shown, out)


def _read_bytes(path: Path, s: LoaderSettings) -> bytes:
    """The bytes of a file, decompressed if its name ends in .gz, at most ``max_file_mb``.

    A .gz file is decompressed only up to the limit (a small file can expand a
    thousandfold); a plain one is measured before it is read. Raises :class:`_TooLarge`,
    or ``OSError`` / ``EOFError`` / ``zlib.error`` for a corrupt gzip stream.
    """
    limit = int(s.max_file_mb * 1e6)
    if _is_gzip_name(path.name):
        with gzip.open(path, "rb") as handle:
            data = handle.read(limit + 1)
        if len(data) > limit:
            raise _TooLarge(path.stat().st_size, compressed=True)
        return data
    size = path.stat().st_size
    if size > limit:
        raise _TooLarge(size, compressed=False)
    return path.read_bytes()


def _decode(data: bytes, shown: str, out: _Collector) -> str | None:
    """UTF-8 text (a leading byte-order mark dropped); a problem naming the line if not."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        seen = err.object  # without a byte-order mark: err.start counts from there
        line = seen.count(b"\n", 0, err.start) + 1
        out.add(
            shown,
            f"line {line}",
            f"byte 0x{seen[err.start]:02X} is not UTF-8 text ({err.reason}); every file of "
            "the format is UTF-8: save it as UTF-8 (from Latin-1: iconv -f latin1 -t utf-8)",
        )
        return None


# -- condition.yaml ------------------------------------------------------------------------------
def _is_number(x: Any) -> bool:
    """A plain finite number (an integer beyond the float range is not)."""
    if not isinstance(x, int | float) or isinstance(x, bool):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


class _YamlLoader(yaml.SafeLoader):
    """Safe YAML that records keys given twice in one mapping (``duplicates``: key, first
    line, second line), which PyYAML would resolve silently by keeping the last value."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.duplicates: list[tuple[Any, int, int]] = []

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep=deep)
        except ValueError as err:  # a date such as 2006-13-45, an integer of 5000 digits
            reason = str(err).split(";")[0]
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"{cut(reason, 100)}: {quote(node.value)}; quote the value if it is text",
                node.start_mark,
            ) from None

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # keys merged in with <<: may be overridden, on purpose
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                if key in seen:
                    self.duplicates.append((key, seen[key], line))
                else:
                    seen[key] = line
            except TypeError:
                continue  # an unhashable key: the base class reports it
        return super().construct_mapping(node, deep=deep)


#: What :func:`_load_yaml` returns for a file that is not YAML.
_NOT_YAML = object()


def _load_yaml(text: str, path: Path, out: _Collector) -> Any:
    """YAML ``text`` parsed (:data:`_NOT_YAML` if it cannot be); problems added: the syntax,
    and every key given twice."""
    loader = _YamlLoader(text)
    try:
        data = loader.get_single_data()
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(err, "problem", None) or str(err)
        out.add(path, where, f"is not valid YAML ({cut(problem, 200)})")
        return _NOT_YAML
    finally:
        loader.dispose()
    for key, first, again in loader.duplicates:
        out.add(
            path,
            f"line {again}",
            f"key {quote(key)} is given twice (first at line {first}); YAML would keep the "
            "last value without a word: delete the one that is wrong",
        )
    return data


def _read_info(
    folder: Path, root: Path, s: LoaderSettings, out: _Collector
) -> ConditionInfo | None:
    path = folder / CONDITION_FILE
    wrong = _locate(folder, root, CONDITION_FILE, s)
    if wrong is not None and wrong[0].startswith(_MISSING):
        out.add(
            path,
            None,
            f"missing{wrong[0].removeprefix(_MISSING)}; every condition folder needs a "
            f"{CONDITION_FILE} with keys "
            f"{', '.join(REQUIRED_KEYS)} (and optional notes)",
        )
        return None
    if wrong is not None:
        out.add(path, None, f"{wrong[0]}; {wrong[1]}")
        return None
    text = _read_text(path, str(path), s, out)
    if text is None:
        return None
    n_before = len(out.problems)
    data = _load_yaml(text, path, out)
    if data is _NOT_YAML:
        return None
    if data is None:
        out.add(
            path, None, f"is empty; expected a YAML mapping with keys {', '.join(REQUIRED_KEYS)}"
        )
        return None
    if not isinstance(data, dict):
        out.add(
            path,
            None,
            f"must be a YAML mapping of keys {', '.join(REQUIRED_KEYS)}, got {type(data).__name__}",
        )
        return None
    for key in REQUIRED_KEYS:
        if key not in data:
            out.add(
                path, f"key {key!r}", "missing (required keys: " + ", ".join(REQUIRED_KEYS) + ")"
            )

    cid = data.get("id")
    if "id" in data:
        if cid is None:
            out.add(path, "key 'id'", f"is empty; expected the folder's name, id: {folder.name}")
        elif not isinstance(cid, str):
            out.add(
                path,
                "key 'id'",
                f"must be a string (quote it, id: '{folder.name}'), got {type(cid).__name__} "
                f"{quote(cid)}",
            )
        elif cid != folder.name:
            out.add(
                path,
                "key 'id'",
                f"is {quote(cid)} but the folder is named {folder.name!r}; they "
                "must be equal (rename the folder or change id)",
            )
        elif not _ID_PATTERN.match(cid):
            out.add(
                path,
                "key 'id'",
                f"{quote(cid)} may contain only letters, digits, '_', '.', '-' "
                "and must start with a letter or digit (it names output paths)",
            )

    force = data.get("normal_force_N")
    if "normal_force_N" in data and not (_is_number(force) and force > 0):
        out.add(
            path,
            "key 'normal_force_N'",
            f"must be a positive number (the brake's normal force in N), got {quote(force)}",
        )

    temp = data.get("temperature_C")
    if "temperature_C" in data:
        if not (isinstance(temp, list | tuple) and len(temp) == 2 and all(map(_is_number, temp))):
            out.add(
                path,
                "key 'temperature_C'",
                f"must be a pair [low, high] of numbers in degC "
                f"(write [20, 20] for a single value), got {quote(temp)}",
            )
        elif temp[0] > temp[1]:
            out.add(
                path,
                "key 'temperature_C'",
                f"low {g6(temp[0])} > high {g6(temp[1])}; expected [low, high] with low <= high",
            )
        elif temp[0] <= -273.15:
            out.add(
                path, "key 'temperature_C'", f"{quote(temp)} is below absolute zero; expected degC"
            )

    lub = data.get("lubricant")
    if "lubricant" in data and not (isinstance(lub, str) and lub.strip()):
        out.add(
            path,
            "key 'lubricant'",
            f"must be a non-empty string (e.g. 'ondina oil 68', or "
            f"'none' for a dry contact), got {quote(lub)}",
        )

    known = data.get("known")
    if "known" in data:
        _check_known(path, known, out)

    notes = data.get("notes", "")
    if notes is None:
        notes = ""
    if not isinstance(notes, str):
        out.add(path, "key 'notes'", f"must be text, got {type(notes).__name__}")

    if len(out.problems) > n_before:
        return None
    extra = {k: v for k, v in data.items() if k not in (*REQUIRED_KEYS, "notes")}
    return ConditionInfo(
        id=cid,
        normal_force_N=float(force),
        temperature_C=(float(temp[0]), float(temp[1])),
        lubricant=lub,
        known={str(k): float(v) for k, v in known.items()},
        notes=notes,
        path=folder,
        extra=extra,
    )


def _check_known(path: Path, known: Any, out: _Collector) -> None:
    names = ", ".join(UNITS)
    if not isinstance(known, dict):
        got = quote(known) if known is None else f"{type(known).__name__} {quote(known)}"
        out.add(
            path,
            "key 'known'",
            f"must be a mapping of parameter name to number (e.g. known: {{k_m: 4.3228}}), "
            f"got {got}",
        )
        return
    for key, value in known.items():
        where = f"key 'known.{cut(str(key))}'"
        if key not in UNITS:
            out.add(path, where, f"unknown parameter {quote(key)}; expected one of: {names}")
        elif not _is_number(value):
            out.add(path, where, f"must be a finite number in {UNITS[key]}, got {quote(value)}")
        elif key in _POSITIVE and value <= 0:
            out.add(path, where, f"must be > 0 [{UNITS[key]}], got {quote(value)}")
    if not any(k in UNITS and k not in _SCALE_FREE for k in known):
        out.add(
            path,
            "key 'known'",
            "must fix at least one parameter that carries the torque "
            "scale (e.g. k_m [N m/V] from the motor's datasheet): from motion data alone, "
            "torques and inertias are identifiable only up to one common factor; got "
            f"{quote(known)}",
        )


# -- runs.csv ------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Row:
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
    if not _is_log_name(norm):
        return None, f"file {quote(entry)} must end in .csv or .csv.gz"
    if norm == MANIFEST_FILE:
        return None, f"file must not be {MANIFEST_FILE} itself"
    return norm, None


#: Control characters (other than tab) have no place in a field of runs.csv.
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")


def _read_manifest(
    folder: Path, root: Path, s: LoaderSettings, out: _Collector
) -> list[_Row] | None:
    path = folder / MANIFEST_FILE
    wrong = _locate(folder, root, MANIFEST_FILE, s)
    if wrong is not None and wrong[0].startswith(_MISSING):
        out.add(
            path,
            None,
            f"missing{wrong[0].removeprefix(_MISSING)}; every condition folder needs a "
            f"{MANIFEST_FILE} with "
            f"columns {','.join(MANIFEST_COLUMNS)} (one row per run, in recorded order)",
        )
        return None
    if wrong is not None:
        out.add(path, None, f"{wrong[0]}; {wrong[1]}")
        return None
    text = _read_text(path, str(path), s, out)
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
            f"missing column(s) {', '.join(missing)}; found {_names_text(header)}; expected "
            f"{','.join(MANIFEST_COLUMNS)}[,started_at]{_separator_hint(header)}",
        )
        return None
    dup = sorted(h for h, n in Counter(header).items() if n > 1)
    if dup:
        out.add(path, "header", f"duplicate column(s) {', '.join(dup)}")
        return None
    if len(lines) == 1:
        out.add(path, None, "lists no runs; expected one row per run after the header")
        return None

    rows: list[_Row] = []
    seen_run: dict[str, int] = {}
    seen_file: dict[str, int] = {}
    previous_time: tuple[int, datetime] | None = None
    u_lo, u_hi = s.u_range
    for i, cells in enumerate(lines[1:], start=1):
        where = f"row {i}"
        n_before = len(out.problems)
        if len(cells) != len(header):
            out.add(path, where, f"has {len(cells)} fields but the header has {len(header)}")
            rows.append(_Row(i, "", None, "", None, "", None, {}, False))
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
            rows.append(_Row(i, "", None, "", None, "", None, {}, False))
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
        rows.append(_Row(i, run_id, file, purpose, u_c, start, started_at, extra, valid))
    return rows


def _unlisted_files(folder: Path, listed: set[str]) -> list[str]:
    found = []
    for p in folder.rglob("*"):
        rel = p.relative_to(folder)
        if any(part.startswith(".") for part in rel.parts) or not p.is_file():
            continue
        name = rel.as_posix()
        if name == MANIFEST_FILE or not _is_log_name(name):
            continue
        if name not in listed:
            found.append(name)
    return sorted(found)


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


def _parser_problem(err: Exception, shown: str, gz: bool, out: _Collector) -> None:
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
    text_of_file: str, names: Sequence[str], df: pd.DataFrame, shown: str, out: _Collector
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
                idx5 = idx[:_MAX_LISTED]
                labels = None if kind == "empty cell" else [quote(cells.iloc[k]) for k in idx5]
                out.add(
                    shown,
                    f"column {c!r}",
                    f"{len(idx)} {kind}{'s' if len(idx) > 1 else ''} "
                    f"at {_rows_text(rows, labels)}; expected {expected}",
                )
    return arrays if ok else None


def _check_log(
    path: Path, shown: str, row: _Row | None, s: LoaderSettings, out: _Collector
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]] | None:
    """Read and check one log; returns (required columns, extra numeric channels) when clean."""
    n_before = len(out.problems)
    gz = _is_gzip_name(path.name)
    text = _read_text(path, shown, s, out)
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
        hint = _separator_hint(names)
        if not hint and all(_looks_numeric(c) for c in names):
            hint = " (the first line must be the header)"
        out.add(
            shown,
            "header",
            f"missing column(s) {', '.join(missing)}; found "
            f"{_names_text(names)}; expected {','.join(LOG_COLUMNS)}{hint}",
        )
        return None
    twice = {n: [i + 1 for i, m in enumerate(names) if m == n]
             for n, k in Counter(names).items() if k > 1 and n}
    if twice:
        listed = "; ".join(
            f"{cut(n)!r} at columns {', '.join(map(str, cols[:_MAX_LISTED]))}"
            for n, cols in list(twice.items())[:_MAX_LISTED]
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
        _check_arrays(arrays, shown, row, s, out)
    return (arrays, channels) if len(out.problems) == n_before else None


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _at(t: FloatArray, k: int) -> str:
    """Location of sample k (0-based): 1-based data row and its t value."""
    return f"row {k + 1} (t={g6(t[k])} s)"


def _check_arrays(
    a: Mapping[str, FloatArray], shown: str, row: _Row | None, s: LoaderSettings, out: _Collector
) -> None:
    """All content checks of one log; ``row`` (its runs.csv row) enables the manifest checks."""
    t, u = a["t"], a["u"]
    n = t.size
    if n < s.min_samples:
        out.add(
            shown, None, f"has only {n} samples; expected at least min_samples = {s.min_samples}"
        )
    dt = np.diff(t)
    increasing = True
    if n >= 2:
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            increasing = False
            rows = [int(k) + 2 for k in bad]
            labels = [f"t={g6(t[k + 1])} after {g6(t[k])}" for k in bad[:_MAX_LISTED]]
            out.add(
                shown,
                "column 't'",
                f"not strictly increasing at {_rows_text(rows, labels)}; "
                "expected strictly increasing times in s (write t with enough digits)",
            )
    if increasing and n >= 2:
        duration = float(t[-1] - t[0])
        if duration < s.min_duration_s:
            out.add(
                shown,
                None,
                f"lasts only {g6(duration)} s (t = {g6(t[0])} .. {g6(t[-1])}); "
                f"expected at least min_duration_s = {g6(s.min_duration_s)} s",
            )
        median = float(np.median(dt))
        gaps = np.flatnonzero(dt > s.gap_factor * median)
        if gaps.size:
            rows = [int(k) + 2 for k in gaps]
            labels = [f"{g6(dt[k])} s after t={g6(t[k])}" for k in gaps[:_MAX_LISTED]]
            out.add(
                shown,
                "column 't'",
                f"{gaps.size} gap{'s' if gaps.size > 1 else ''} in the "
                f"sampling at {_rows_text(rows, labels)}; the median interval is {g6(median)} "
                f"s and intervals longer than gap_factor = {g6(s.gap_factor)} times it are "
                "gaps; expected a log without lost samples (split it into runs)",
            )
    u_lo, u_hi = s.u_range
    outside = np.flatnonzero((u < u_lo) | (u > u_hi))
    if outside.size:
        out.add(
            shown,
            "column 'u'",
            f"{outside.size} sample{'s' if outside.size > 1 else ''} "
            f"outside the amplifier's range u_range = [{g6(u_lo)}, {g6(u_hi)}] V, first at "
            f"{_at(t, int(outside[0]))} (u = {g6(u[outside[0]])} V); observed u in "
            f"[{g6(u.min())}, {g6(u.max())}] V",
        )
    if increasing and n >= 2:
        for name in ("theta_u", "theta_l"):
            for where, what in _angle_problems(name, t, a[name], dt, s):
                out.add(shown, where, what)
    if row is not None and row.valid and row.purpose == "steady_state" and increasing and n >= 2:
        _check_manifest_agreement(t, u, shown, row, s, out)
        _check_direction(a, shown, row, out)


def _check_direction(a: Mapping[str, FloatArray], shown: str, row: _Row, out: _Collector) -> None:
    """At a constant u_c, both discs end up turning in the direction of u_c (k_m > 0, eq. 1).

    A net rotation of more than one turn against ``sign(u_c)`` means an encoder counting the
    other way (or a sign flip of u). One turn of slack leaves room for the string's wind-up
    (``T_sl / k_theta`` = 3.6 rad in Table 1) and for transients.
    """
    if row.u_c is None or row.u_c == 0:
        return
    sign = 1.0 if row.u_c > 0 else -1.0
    for name in ("theta_u", "theta_l"):
        net = float(a[name][-1] - a[name][0])
        if sign * net < -_TWO_PI:
            out.add(
                shown,
                f"column {name!r}",
                f"{name} turns by {g6(net, signed=True)} rad over the run, against the sign "
                f"of u_c = {g6(row.u_c)} V; expected a positive u to turn both discs in the "
                "positive direction (flip the sign of this encoder's angle)",
            )


def _check_manifest_agreement(
    t: FloatArray, u: FloatArray, shown: str, row: _Row, s: LoaderSettings, out: _Collector
) -> None:
    assert row.u_c is not None
    u_c, tol = row.u_c, s.u_c_tolerance
    t_tail = t[-1] - s.final_fraction * (t[-1] - t[0])
    tail = t >= t_tail
    u_final = float(np.median(u[tail]))
    pct = f"{100 * s.final_fraction:g} %"
    if abs(u_final - u_c) > tol:
        out.add(
            shown,
            f"last {pct} (t >= {g6(t_tail)} s)",
            f"final voltage (median of u) is "
            f"{g6(u_final)} V but {MANIFEST_FILE} row {row.row} gives u_c = {g6(u_c)} V; "
            f"expected agreement within u_c_tolerance = {g6(tol)} V",
        )
        return
    # A running median over _SPIN_UP_MEDIAN samples keeps noise on a measured u from passing
    # for a spin-up; a real spin-up lasts seconds, i.e. thousands of samples.
    smooth = median_filter(u, size=min(_SPIN_UP_MEDIAN, u.size), mode="nearest")
    sign = 1.0 if u_c >= 0 else -1.0
    above = (sign * smooth > abs(u_c) + tol) if u_c != 0 else (np.abs(smooth) > tol)
    above_idx = np.flatnonzero(above)
    if row.start == "spun_up" and above_idx.size == 0:
        out.add(
            shown,
            "column 'u'",
            f"{MANIFEST_FILE} row {row.row} says start = spun_up but u "
            f"never exceeds |u_c| = {g6(abs(u_c))} V (+ {g6(tol)} V); expected the log to "
            "hold its own spin-up (a high voltage, then the step to u_c), or start = rest",
        )
    elif row.start == "rest" and above_idx.size:
        k0, k1 = int(above_idx[0]), int(above_idx[-1])
        out.add(
            shown,
            "column 'u'",
            f"{MANIFEST_FILE} row {row.row} says start = rest but u "
            f"exceeds |u_c| = {g6(abs(u_c))} V in {above_idx.size} samples (t = {g6(t[k0])} "
            f".. {g6(t[k1])} s, up to {g6(float(np.max(np.abs(u))))} V), which looks like a "
            "spin-up; expected start = spun_up for such a run",
        )


#: Jumps beyond this [rad] are no wrapped angle (thousands of turns in one sample).
_JUMP_HINT_MAX = 1e4


def _jump_hint(d: float) -> str:
    if not abs(d) < _JUMP_HINT_MAX:  # also inf and nan
        return " (far beyond any wrap: a corrupt value, an encoder glitch or a counter reset?)"
    k = round(d / _TWO_PI)
    if k != 0 and abs(d - k * _TWO_PI) < 1.0:
        return f" (close to {k:+d} x 2 pi: the angle looks wrapped)"
    k360 = round(d / 360.0)
    if k360 != 0 and abs(d - 360.0 * k360) < 18.0:
        return f" (close to {k360:+d} x 360: the angle looks like degrees wrapped at 360)"
    return " (a discontinuity: encoder glitch or counter reset?)"


def _angle_problems(
    name: str, t: FloatArray, theta: FloatArray, dt: FloatArray, s: LoaderSettings
) -> list[tuple[str, str]]:
    """Wrapped angles and angles in degrees; see docs/data-format.md, "Checks".

    Rules, in this order, at most one problem per angle:

    1. *Jumps.* A change between consecutive samples larger than
       ``max(pi, omega_max_plausible * dt)``: no legitimate continuous angle moves half a turn
       in one sample unless the sampling is slower than ``omega_max / pi`` (32 Hz by default).
    2. *Confined wrapping* (slow sampling): values inside ``[0, 2 pi]`` or ``[-pi, pi]`` that
       change by more than pi between samples.
    3. *Speed.* The speed over ``speed_window_s`` exceeds ``omega_max_plausible`` anywhere.
    4. *Degree quantum* (``check_degree_quantum``): the increments are whole multiples of a
       quantum ``q`` with ``360/q`` a whole number of counts per revolution while ``2 pi/q``
       is not.
    """
    d = np.diff(theta)
    expected = "expected continuous (unwrapped) angles in rad, as counted by an incremental encoder"
    limit = np.maximum(math.pi, s.omega_max_plausible * dt)
    jumps = np.flatnonzero(np.abs(d) > limit)
    if jumps.size:
        k = int(jumps[0])
        more = f"; {jumps.size} such jumps in all" if jumps.size > 1 else ""
        return [
            (
                _at(t, k + 1),
                f"{name} jumps by {g6(d[k], signed=True)} rad from the previous sample"
                f"{_jump_hint(float(d[k]))}{more}; {expected}",
            )
        ]
    lo, hi = float(theta.min()), float(theta.max())
    eps = 1e-9 * max(1.0, abs(lo), abs(hi))
    confined = (lo >= -eps and hi <= _TWO_PI + eps) or (
        lo >= -math.pi - eps and hi <= math.pi + eps
    )
    big = np.flatnonzero(np.abs(d) > math.pi)
    if confined and big.size:
        k = int(big[0])
        return [
            (
                _at(t, k + 1),
                f"{name} stays within [{g6(lo)}, {g6(hi)}] rad and jumps by "
                f"{g6(d[k], signed=True)} rad from the previous sample ({big.size} such "
                f"jumps): it looks wrapped to one turn; {expected}",
            )
        ]

    quantum = _degree_quantum(theta) if s.check_degree_quantum else None
    degree_hint = (
        f"; its increments are multiples of {g6(quantum[0])} = 360/{quantum[1]}, the step of a "
        f"{quantum[1]} counts/rev encoder in degrees"
        if quantum
        else ""
    )
    n = t.size
    i = np.arange(n - 1)
    j = np.maximum(np.searchsorted(t, t[:-1] + s.speed_window_s, side="left"), i + 1)
    keep = j < n
    if not np.any(keep):
        i, j = np.array([0]), np.array([n - 1])
    else:
        i, j = i[keep], j[keep]
    speed = np.abs(theta[j] - theta[i]) / (t[j] - t[i])
    top = int(np.argmax(speed))
    if speed[top] > s.omega_max_plausible:
        v = float(speed[top])
        return [
            (
                _at(t, int(i[top])),
                f"{name} implies a speed of {g6(v)} rad/s (over "
                f"{g6(float(t[j[top]] - t[i[top]]))} s), beyond omega_max_plausible = "
                f"{g6(s.omega_max_plausible)} rad/s; if the angles are in degrees that is "
                f"{g6(math.radians(v))} rad/s: convert them with numpy.deg2rad"
                f"{degree_hint}; expected angles in rad",
            )
        ]
    if quantum:
        q, n_deg, n_rad = quantum
        return [
            (
                f"column {name!r}",
                f"{name} looks like degrees: its increments are multiples "
                f"of {g6(q)} = 360/{n_deg}, the step of a {n_deg} counts/rev encoder in degrees "
                f"(in rad it would be 2 pi/{g6(n_rad)}, not a whole number of counts); convert "
                "with numpy.deg2rad, or set check_degree_quantum: false if the encoder really "
                f"has {g6(n_rad)} counts per revolution in rad; expected angles in rad",
            )
        ]
    return []


def _degree_quantum(theta: FloatArray) -> tuple[float, int, float] | None:
    """``(q, 360/q, 2 pi/q)`` when ``theta`` is cleanly quantised with a degree-like quantum.

    The quantum ``q`` is the smallest non-zero increment (above float-formatting noise),
    refined by least squares over all increments (:func:`stickslip.signals.encoder_quantum`);
    the rule needs every increment to be a whole multiple of it within ``_QUANTUM_TOLERANCE``
    (else the signal is not recognisably encoder counts, e.g. written with too few digits, and
    the rule stays silent), and at least 10 of them. The tight tolerance also keeps a signal
    that never moves by less than m counts per sample from passing m counts off as the quantum
    unless m > 1/_QUANTUM_TOLERANCE, i.e. more than half a turn per sample (already rejected as
    a jump) for encoders up to 4000 counts/rev. Then ``360/q`` to be a whole number N >= 4 and
    ``2 pi/q`` not to be one, both judged with a tolerance that grows with the uncertainty of
    ``q``.
    """
    nz = increments(theta)
    if nz.size < 10:
        return None
    found = encoder_quantum(nz, tolerance=_QUANTUM_TOLERANCE, share=1.0, max_divisor=1,
                            refine=math.inf)
    if found is None:
        return None
    q = found
    counts = np.rint(nz / float(nz.min()))
    residual = nz - counts * q
    rel = float(np.sqrt(np.sum(residual**2))) / float(counts.sum()) / q + 1e-12
    n_deg, n_rad = 360.0 / q, _TWO_PI / q
    tol_deg, tol_rad = max(1e-3, 4 * n_deg * rel), max(1e-3, 4 * n_rad * rel)
    if tol_deg > 0.1 or n_deg < 4 or n_deg > 1e6:
        return None
    if abs(n_deg - round(n_deg)) <= tol_deg and abs(n_rad - round(n_rad)) > tol_rad:
        return q, int(round(n_deg)), n_rad
    return None


# -- the loader ----------------------------------------------------------------------------------
def load_condition(
    path: str | Path, settings: LoaderSettings | Mapping[str, Any] | None = None, **options: Any
) -> Condition:
    """Read and validate one condition folder.

    Parameters
    ----------
    path : str or pathlib.Path
        The condition folder, ``data/raw/<condition>``.
    settings : LoaderSettings or mapping, optional
        The checks' thresholds (a mapping is read with :meth:`LoaderSettings.from_mapping`).
    **options
        Fields of :class:`LoaderSettings` (``u_range``, ``gap_factor``, ``min_duration_s``,
        ``min_samples``, ``u_c_tolerance``, ``final_fraction``, ``omega_max_plausible``,
        ``speed_window_s``, ``check_degree_quantum``, ``max_file_mb``,
        ``allow_external_links``), overriding ``settings``. ``u_range`` is required one way or
        the other.

    Returns
    -------
    Condition
        Metadata and runs in recorded order (``Run.order`` = row of ``runs.csv``, from 1).

    Raises
    ------
    LogFormatError
        Listing every problem found in the folder (all files are checked before raising).
    ValueError
        For invalid settings.
    """
    s = _settings(settings, options)
    folder = Path(path)
    if not folder.is_dir():
        what = "is not a folder"
        if folder.is_symlink() and not folder.exists():
            what = f"is a symbolic link to {os.readlink(folder)!r}, which does not exist"
        raise LogFormatError(
            folder,
            [
                Problem(
                    str(folder),
                    None,
                    f"{what}; expected data/raw/<condition>/ with condition.yaml and runs.csv",
                )
            ],
        )
    out = _Collector()
    root = folder.resolve()  # a linked condition folder is read where it lives
    info = _read_info(folder, root, s, out)
    rows = _read_manifest(folder, root, s, out)
    logs: dict[int, tuple[dict[str, FloatArray], dict[str, FloatArray]]] = {}
    if rows is not None:
        listed = {r.file for r in rows if r.file is not None}
        for r in rows:
            if r.file is None:
                continue
            log_path = folder / r.file
            shown = str(log_path)
            wrong = _locate(folder, root, r.file, s)
            if wrong is not None:
                what, fix = wrong
                out.add(
                    shown,
                    None,
                    f"listed in {MANIFEST_FILE} row {r.row} (run {quote(r.run)}) but {what}; "
                    + fix.replace("the file", "the log"),
                )
                continue
            result = _check_log(log_path, shown, r, s, out)
            if result is not None:
                logs[r.row] = result
        unlisted = _unlisted_files(folder, listed)
        if unlisted:
            out.add(
                folder / MANIFEST_FILE,
                None,
                f"data file{'s' if len(unlisted) > 1 else ''} "
                f"in the folder not listed in {MANIFEST_FILE}: {', '.join(unlisted)}; list "
                "each in a row (with its purpose) or move it out of the folder",
            )
        purposes_ok = all(r.purpose in PURPOSES for r in rows)
        if purposes_ok and not any(r.purpose == "steady_state" for r in rows):
            out.add(
                folder / MANIFEST_FILE,
                "column 'purpose'",
                "the condition has no "
                "steady_state runs; expected at least one (the experiments compare steady "
                "states at constant voltages u_c)",
            )
    if out.problems:
        raise LogFormatError(folder, out.problems)
    assert info is not None and rows is not None
    runs = []
    for r in rows:
        arrays, channels = logs[r.row]
        runs.append(
            Run(
                run=r.run,
                file=str(r.file),
                purpose=r.purpose,
                start=r.start,
                u_c=r.u_c,
                order=r.row,
                started_at=r.started_at,
                channels=channels,
                extra=r.extra,
                path=folder / str(r.file),
                **arrays,
            )
        )
    return Condition(info=info, runs=tuple(runs))


def _settings(
    settings: LoaderSettings | Mapping[str, Any] | None, options: Mapping[str, Any]
) -> LoaderSettings:
    names = {f.name for f in dataclasses.fields(LoaderSettings)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise TypeError(
            f"load_condition got unknown option(s) {unknown}; expected: {sorted(names)}"
        )
    if settings is None:
        if "u_range" not in options:
            raise ValueError(
                "load_condition needs u_range = (u_min, u_max), the amplifier's "
                "range in V (from config), or a LoaderSettings"
            )
        return LoaderSettings(**options)
    if not isinstance(settings, LoaderSettings):
        settings = LoaderSettings.from_mapping(settings)
    return dataclasses.replace(settings, **options) if options else settings


# -- writers -------------------------------------------------------------------------------------
def write_run_csv(
    path: str | Path,
    t: npt.ArrayLike,
    u: npt.ArrayLike,
    theta_u: npt.ArrayLike,
    theta_l: npt.ArrayLike,
    *,
    channels: Mapping[str, npt.ArrayLike] | None = None,
    float_format: str = "%.10g",
) -> Path:
    """Write one log: header ``t,u,theta_u,theta_l[,channels...]``, one sample per line.

    Gzipped when ``path`` ends in ``.gz`` (``mtime=0``, no name in the header), so equal inputs
    give equal bytes. Values are written as given (NaN included): validation is the loader's
    job, and tests write bad files on purpose. ``"%.10g"`` keeps 1 us at t = 1000 s and well
    under one count of a 10^5 counts/rev encoder at 10^4 rad.
    """
    path = Path(path)
    columns = {"t": t, "u": u, "theta_u": theta_u, "theta_l": theta_l, **dict(channels or {})}
    data = [np.asarray(v, dtype=np.float64) for v in columns.values()]
    n = data[0].shape
    if any(v.ndim != 1 or v.shape != n for v in data):
        raise ValueError(
            f"all columns must be 1-D of equal length, got shapes "
            f"{ {k: np.shape(v) for k, v in columns.items()} }"
        )
    line = ",".join([float_format] * len(data)) + "\n"
    body = "".join([line % row for row in zip(*(v.tolist() for v in data), strict=True)])
    raw = (",".join(columns) + "\n" + body).encode("ascii")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.name.endswith(".gz"):
        raw = gzip.compress(raw, compresslevel=6, mtime=0)
    path.write_bytes(raw)
    return path


class _Dumper(yaml.SafeDumper):
    """Safe YAML with tuples as flow sequences: ``temperature_C: [25.0, 30.0]``."""


_Dumper.add_representer(
    tuple, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


def write_condition(
    folder: str | Path, info: ConditionInfo, runs: Sequence[Run], *, float_format: str = "%.10g"
) -> Path:
    """Write a condition folder: ``condition.yaml``, ``runs.csv`` and each run's log.

    Runs are written in the given order (which becomes the recorded order; ``Run.order`` is
    ignored). The folder should be named ``info.id`` for the loader to accept it; files already
    in the folder are left alone (a stale log would then be reported as unlisted).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    meta: dict[str, Any] = {
        "id": info.id,
        "normal_force_N": float(info.normal_force_N),
        "temperature_C": (float(info.temperature_C[0]), float(info.temperature_C[1])),
        "lubricant": info.lubricant,
        "known": {str(k): float(v) for k, v in info.known.items()},
        "notes": info.notes,
        **info.extra,
    }
    (folder / CONDITION_FILE).write_text(
        yaml.dump(meta, Dumper=_Dumper, sort_keys=False, allow_unicode=True), encoding="utf-8"
    )
    header = list(MANIFEST_COLUMNS)
    if any(r.started_at for r in runs):
        header.append("started_at")
    for r in runs:
        header += [k for k in r.extra if k not in header]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for r in runs:
        rec = {
            "run": r.run,
            "file": r.file,
            "purpose": r.purpose,
            "u_c": "" if r.u_c is None else repr(float(r.u_c)),
            "start": r.start,
            "started_at": r.started_at or "",
            **r.extra,
        }
        writer.writerow([rec.get(h, "") for h in header])
    (folder / MANIFEST_FILE).write_text(buf.getvalue(), encoding="utf-8")
    for r in runs:
        write_run_csv(
            folder / r.file,
            r.t,
            r.u,
            r.theta_u,
            r.theta_l,
            channels=r.channels,
            float_format=float_format,
        )
    return folder
