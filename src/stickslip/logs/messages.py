"""The loader's messages: a :class:`Problem` (file, where, what to fix), the
:class:`LogFormatError` that lists them all, and the helpers that keep every message readable
whatever a file holds (:func:`g6` for numbers, :func:`quote` for values, :func:`cut` for text;
public: the config's checks and the report's tracking use them too).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_LISTED",
    "Collector",
    "LogFormatError",
    "Problem",
    "cut",
    "g6",
    "names_text",
    "quote",
    "rows_text",
    "separator_hint",
]

MAX_LISTED = 5  # rows quoted per problem before "... and N more"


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


def separator_hint(names: Sequence[str]) -> str:
    """A hint when a header's first field holds another separator than ','."""
    first = names[0] if names else ""
    if ";" in first:
        return " (the file seems to use ';' as separator; use ',')"
    if "\t" in first:
        return " (the file seems to use tabs as separator; use ',')"
    return ""


def names_text(names: Sequence[str]) -> str:
    """Column names found in a header, for a message (each cut, at most _NAMES_LIMIT)."""
    text = ", ".join(cut(n) for n in names[:_NAMES_LIMIT])
    return text + (f", ... ({len(names)} columns)" if len(names) > _NAMES_LIMIT else "")


def rows_text(rows: Sequence[int], label: Sequence[str] | None = None) -> str:
    """``"rows 3 (label), 7 (label)"``: at most MAX_LISTED rows (and labels), then
    ``"... and N more"``."""
    shown = [f"{r}" + (f" ({label[i]})" if label else "") for i, r in enumerate(rows[:MAX_LISTED])]
    text = ("row " if len(rows) == 1 else "rows ") + ", ".join(shown)
    if len(rows) > MAX_LISTED:
        text += f" ... and {len(rows) - MAX_LISTED} more"
    return text


class Collector:
    """The problems found so far in a condition folder, in the order found."""

    def __init__(self) -> None:
        self.problems: list[Problem] = []

    def add(self, file: str | Path, where: str | None, what: str) -> None:
        self.problems.append(Problem(str(file), where, what))
