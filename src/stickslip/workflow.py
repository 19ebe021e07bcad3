"""Helpers the workflow's scripts share: logging, checksums, the ingest policy.

The scripts in ``workflow/scripts/`` hold no science; what they have in common lives here.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .logs import LoaderSettings, LogFormatError, load_condition

log = logging.getLogger(__name__)

INGEST_FILE = "ingest.json"


def setup_logging(path: str | Path) -> None:
    """Send the job's logging (and warnings) to its Snakemake log file."""
    logging.basicConfig(filename=str(path), filemode="w", level=logging.INFO, force=True,
                        format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    logging.captureWarnings(True)


def folder_checksum(folder: str | Path) -> str:
    """SHA-256 over the relative paths and bytes of every file in ``folder`` (sorted)."""
    folder = Path(folder)
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(path.relative_to(folder).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def ingest_condition(folder: str | Path, settings: LoaderSettings | Mapping[str, Any],
                     results_dir: str | Path, on_invalid: str = "report") -> dict[str, Any]:
    """Validate one condition folder and describe it for the rest of the pipeline.

    Returns (and the ``ingest_condition`` rule writes to ``results/<condition>/ingest.json``)
    ``{condition, valid, checksum, problems, info, runs}``. For an invalid condition, with
    ``on_invalid="report"``, the problems are recorded, every earlier result of the condition
    in ``results_dir`` is deleted (so no stale result survives as if fresh), and no later stage
    runs for it; with ``on_invalid="fail"`` the :class:`~stickslip.logs.LogFormatError` is
    raised and the workflow stops.
    """
    folder = Path(folder)
    record: dict[str, Any] = {"condition": folder.name, "folder": str(folder),
                              "checksum": folder_checksum(folder)}
    try:
        condition = load_condition(folder, settings)
    except LogFormatError as err:
        if on_invalid == "fail":
            raise
        log.error("%s", err)
        stale = [p for p in Path(results_dir).iterdir() if p.name != INGEST_FILE] if Path(
            results_dir).is_dir() else []
        for path in stale:
            shutil.rmtree(path) if path.is_dir() else path.unlink()
            log.warning("deleted stale result %s of invalid condition %s", path, folder.name)
        record.update(valid=False, problems=[str(p) for p in err.problems], info=None, runs=[],
                      message=str(err), deleted_stale_results=[str(p) for p in stale])
        return record
    info = condition.info
    record.update(
        valid=True, problems=[],
        info={"id": info.id, "normal_force_N": info.normal_force_N,
              "temperature_C": list(info.temperature_C), "lubricant": info.lubricant,
              "known": dict(info.known), "notes": info.notes},
        runs=json.loads(condition.summary().assign(
            started_at=[r.started_at for r in condition.runs]).to_json(orient="records")),
    )
    log.info("%s: valid, %d runs", folder.name, len(condition.runs))
    return record
