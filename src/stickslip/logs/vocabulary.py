"""The vocabulary of the measured-log format (``docs/data-format.md``): the files of a
condition folder, the columns of ``runs.csv`` and of a run's log, the purposes and starts of a
run, the keys of ``condition.yaml``, and what names a log file."""

from __future__ import annotations

__all__ = [
    "CONDITION_FILE",
    "LOG_COLUMNS",
    "LOG_SUFFIXES",
    "MANIFEST_COLUMNS",
    "MANIFEST_FILE",
    "PURPOSES",
    "REQUIRED_KEYS",
    "STARTS",
    "is_gzip_name",
    "is_log_name",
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
#: Values of the optional ``angle_zero`` of ``condition.yaml``: every run's angles counted from
#: a zero of its own (incremental encoders reset at each run), or from one zero for all runs
#: (an absolute encoder, counters kept across runs, angles referred to an index mark).
ANGLE_ZEROS: tuple[str, ...] = ("per_run", "shared")
#: Optional channel of a run's log: the lower encoder's index output, nonzero at the samples
#: where the disc passed its index mark (once per revolution). With it every run's angle can be
#: referred to the mark, whatever the counter's zero.
INDEX_CHANNEL = "theta_l_index"


def is_log_name(name: str) -> bool:
    """A log's name: ends in .csv or .csv.gz, in any case (Windows loggers write .CSV)."""
    return name.lower().endswith(LOG_SUFFIXES)


def is_gzip_name(name: str) -> bool:
    return name.lower().endswith(".gz")

