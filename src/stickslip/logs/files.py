"""Reading a file of a condition folder safely: where it is (:func:`locate`: case, links out of
the folder, folders and pipes), its size (``max_file_mb``, a ``.gz`` never read whole) and its
text (UTF-8, a byte-order mark dropped; :func:`read_text`); :func:`read_folder_file` for the
folder's own files (``condition.yaml``, ``runs.csv``). Problems go to a
:class:`~stickslip.logs.messages.Collector`."""

from __future__ import annotations

import gzip
import os
import zlib
from pathlib import Path, PurePosixPath

from .messages import Collector, cut, g6
from .settings import LoaderSettings
from .vocabulary import is_gzip_name

__all__ = ["locate", "read_folder_file", "read_text"]


#: How :func:`locate` starts to say that a file is missing.
_MISSING = "does not exist"
_LINK_FIX = (
    "copy the file into the folder (cp --dereference), or link the whole condition folder "
    "instead (data/raw/<condition> -> elsewhere/<condition> is accepted), or set "
    "loader.allow_external_links: true if the target never changes (a git-annex or DataLad "
    "dataset)"
)


def locate(folder: Path, root: Path, rel: str, s: LoaderSettings) -> tuple[str, str] | None:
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


def read_folder_file(
    folder: Path, root: Path, name: str, contents: str, s: LoaderSettings, out: Collector
) -> str | None:
    """The text of the condition folder's own file ``name`` (``condition.yaml``, ``runs.csv``),
    or None with the problem added: missing (the message says that the folder needs it, with
    ``contents``), not a regular file inside the folder (:func:`locate`), or unreadable
    (:func:`read_text`)."""
    path = folder / name
    wrong = locate(folder, root, name, s)
    if wrong is not None and wrong[0].startswith(_MISSING):
        out.add(
            path,
            None,
            f"missing{wrong[0].removeprefix(_MISSING)}; every condition folder needs a "
            f"{name} with {contents}",
        )
        return None
    if wrong is not None:
        out.add(path, None, f"{wrong[0]}; {wrong[1]}")
        return None
    return read_text(path, str(path), s, out)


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


def read_text(path: Path, shown: str, s: LoaderSettings, out: Collector) -> str | None:
    """A file's text (:func:`_read_bytes`, :func:`_decode`), or None with the problem added."""
    try:
        data = _read_bytes(path, s)
    except _TooLarge as err:
        out.add(shown, None, err.what(s))
        return None
    except (OSError, EOFError, zlib.error) as err:
        what = f"cannot be read: {cut(str(err).strip(), 200)}"
        if is_gzip_name(path.name):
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
    if is_gzip_name(path.name):
        with gzip.open(path, "rb") as handle:
            data = handle.read(limit + 1)
        if len(data) > limit:
            raise _TooLarge(path.stat().st_size, compressed=True)
        return data
    size = path.stat().st_size
    if size > limit:
        raise _TooLarge(size, compressed=False)
    return path.read_bytes()


def _decode(data: bytes, shown: str, out: Collector) -> str | None:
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
