"""The loader: the condition folders of a raw-data folder (:func:`discover_conditions`) and one
folder read and validated whole (:func:`load_condition`): every problem collected, then one
:class:`~stickslip.logs.messages.LogFormatError` listing them all, or the
:class:`~stickslip.logs.condition.Condition`."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .condition import Condition, Run
from .files import locate
from .manifest import read_manifest, unlisted_files
from .messages import Collector, LogFormatError, Problem, quote
from .metadata import read_info
from .run_log import check_log
from .settings import LoaderSettings
from .vocabulary import CONDITION_FILE, MANIFEST_FILE, PURPOSES

FloatArray = npt.NDArray[np.float64]

__all__ = ["discover_conditions", "load_condition"]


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
    out = Collector()
    root = folder.resolve()  # a linked condition folder is read where it lives
    info = read_info(folder, root, s, out)
    rows = read_manifest(folder, root, s, out)
    logs: dict[int, tuple[dict[str, FloatArray], dict[str, FloatArray]]] = {}
    if rows is not None:
        listed = {r.file for r in rows if r.file is not None}
        for r in rows:
            if r.file is None:
                continue
            log_path = folder / r.file
            shown = str(log_path)
            wrong = locate(folder, root, r.file, s)
            if wrong is not None:
                what, fix = wrong
                out.add(
                    shown,
                    None,
                    f"listed in {MANIFEST_FILE} row {r.row} (run {quote(r.run)}) but {what}; "
                    + fix.replace("the file", "the log"),
                )
                continue
            result = check_log(log_path, shown, r, s, out)
            if result is not None:
                logs[r.row] = result
        unlisted = unlisted_files(folder, listed)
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
