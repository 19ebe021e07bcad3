"""Measured logs of the drill-string set-up: the on-disk format, its loader and its writers.

One *condition* (a normal force at the brake, a temperature band, a lubricant; Mihajlovic et
al. 2006, sections 2 and 5.2) is one folder ``data/raw/<condition>/`` holding

- ``condition.yaml``: ``id``, ``normal_force_N``, ``temperature_C: [low, high]``,
  ``lubricant``, ``known`` (parameters fixed by other means, e.g. ``k_m``), optional ``notes``
  and ``angle_zero`` (``per_run`` or ``shared``: where the runs' angles are counted from);
- ``runs.csv``: one row per run, in the order in which the runs were recorded, with columns
  ``run, file, purpose, u_c, start`` (and optionally ``started_at``);
- one CSV file per run (``.csv`` or ``.csv.gz``) with columns ``t`` [s], ``u`` [V],
  ``theta_u`` [rad], ``theta_l`` [rad].

The user-facing description is ``docs/data-format.md``; this subpackage is its executable form.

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

The subpackage, by concept (the names below are its public interface, re-exported here):

==================  ==========================================================================
``vocabulary``      the format's file names, columns, purposes, starts, ``condition.yaml`` keys
``condition``       the loaded objects: :class:`ConditionInfo`, :class:`Run`, :class:`Condition`
``settings``        :class:`LoaderSettings`, the thresholds of the checks
``messages``        :class:`Problem`, :class:`LogFormatError`; :func:`g6`, :func:`quote`,
                    :func:`cut` and the other helpers that keep messages readable
``files``           reading a file of the folder safely (case, links, size, UTF-8)
``metadata``        ``condition.yaml``: strict YAML, every key checked
``manifest``        ``runs.csv``: every row checked; logs it does not list
``run_log``         one run's log read: header, table, numeric columns
``checks``          the plausibility checks of a log's samples (times, gaps, ``u`` range,
                    wrapped angles and degrees, agreement with ``runs.csv``)
``loader``          :func:`discover_conditions`, :func:`load_condition`
``writers``         :func:`write_run_csv`, :func:`write_condition`
==================  ==========================================================================
"""

from __future__ import annotations

from .condition import Condition, ConditionInfo, Run
from .loader import discover_conditions, load_condition
from .messages import LogFormatError, Problem, cut, g6, quote
from .settings import LoaderSettings
from .vocabulary import (
    ANGLE_ZEROS,
    CONDITION_FILE,
    INDEX_CHANNEL,
    LOG_COLUMNS,
    MANIFEST_COLUMNS,
    MANIFEST_FILE,
    PURPOSES,
    STARTS,
)
from .writers import write_condition, write_run_csv

__all__ = [
    "ANGLE_ZEROS",
    "CONDITION_FILE",
    "INDEX_CHANNEL",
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
    "cut",
    "discover_conditions",
    "g6",
    "load_condition",
    "quote",
    "write_condition",
    "write_run_csv",
]
