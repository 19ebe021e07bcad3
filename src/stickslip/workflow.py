"""Helpers the workflow's scripts and rules share: logging, checksums, the ingest policy, the
isolation of one condition's failure, the friction variants as jobs, the package sources of a
job.

The scripts in ``workflow/scripts/`` hold no science; what they have in common lives here. Every
job's package sources include this module and what it imports (:func:`package_sources`), so it
imports none of the science it plumbs.

**One condition's failure never stops the others.** A per-condition job runs its work through
:func:`run_condition_job`. If the work raises, or an upstream result of the same condition is a
failure, the job still ends successfully, writing every declared output as a *status
placeholder*: JSON outputs hold a status document (:func:`status_document`: ``status``
``"failed"`` or ``"skipped"``, the ``stage``, the ``message``, the ``log`` file), CSV outputs
a one-row table with the same fields, PNG outputs a blank 1x1 image. Every reader checks the
JSON first (:func:`failure_of`); the report shows the condition's section with what failed
and why, and where the log is. A failure of the workflow itself (a bug in a shared rule, a
full disk) is not caught here: only per-condition work is guarded.
"""

from __future__ import annotations

import ast
import base64
import hashlib
import json
import logging
import shutil
import traceback
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .model import PARAMETER_SETS as BUILTIN_PARAMETER_SETS
from .results import FAILED, SKIPPED, failure_of, status_document

if TYPE_CHECKING:
    from .logs import LoaderSettings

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

    Returns (and the ``ingest_condition`` rule writes to
    ``results/conditions/<condition>/ingest.json``) ``{condition, valid, checksum, problems,
    info, runs}``. For an invalid condition, with
    ``on_invalid="report"``, the problems are recorded, every earlier result of the condition
    in ``results_dir`` is deleted (so no stale result survives as if fresh), and no later stage
    runs for it; with ``on_invalid="fail"`` the :class:`~stickslip.logs.LogFormatError` is
    raised and the workflow stops.
    """
    # Imported here: the loader pulls in scipy.signal and scipy.stats (about 1.5 s), which every
    # other job importing this module for its logging and statuses does not need.
    from .logs import LogFormatError, load_condition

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


# -- one condition's failure ----------------------------------------------------------------------
#: A blank 1x1 PNG: what a figure output of a failed job holds.
_BLANK_PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAQAAAC1HAwCAAAAC0lEQVR42mNkYAAAAAYAAjCB0C8AAAAASUVORK5CYII=")


def write_status_outputs(outputs: Iterable[str | Path], record: Mapping[str, Any]) -> None:
    """Write every output of a job as a status placeholder (module docstring)."""
    for out in outputs:
        path = Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".json":
            path.write_text(json.dumps(record, indent=1) + "\n")
        elif path.suffix == ".csv":
            keys = ("status", "stage", "message", "log")
            cells = ['"' + str(record.get(k) or "").replace('"', '""') + '"' for k in keys]
            path.write_text(",".join(keys) + "\n" + ",".join(cells) + "\n")
        elif path.suffix == ".png":
            path.write_bytes(_BLANK_PNG)
        else:
            path.write_text(f"{record['status']}: {record['message']}\n")


def run_condition_job(work: Callable[[], Any], *, stage: str, outputs: Iterable[str | Path],
                      log_file: str | None, condition: str | None,
                      upstream: Iterable[str | Path] = ()) -> dict[str, Any] | None:
    """Run one condition's ``work`` unless an ``upstream`` result failed; on failure write the
    outputs as placeholders instead of raising (module docstring).

    Returns None when ``work`` ran, else the status document written.
    """
    outputs = [str(o) for o in outputs]
    for path in upstream:
        failed = failure_of(path)
        if failed is not None:
            record = status_document(
                SKIPPED, stage, f"not run: the {failed.get('stage') or 'upstream'} stage "
                f"{failed.get('status', FAILED)} for this condition: {failed.get('message')}",
                failed.get("log"), condition)
            log.warning("%s", record["message"])
            write_status_outputs(outputs, record)
            return record
    try:
        work()
    except Exception as err:  # noqa: BLE001 - isolate any failure of this condition's work
        log.error("%s failed for %s:\n%s", stage, condition, traceback.format_exc())
        record = status_document(FAILED, stage, f"{type(err).__name__}: {err}", log_file,
                                 condition)
        write_status_outputs(outputs, record)
        return record
    return None


def split_failed(paths: Iterable[str | Path]) -> tuple[list[str], dict[str, dict[str, Any]]]:
    """The result files of per-condition jobs, split into results and failures (by condition:
    the name of the file's folder)."""
    ok, failed = [], {}
    for path in paths:
        record = failure_of(path)
        if record is None:
            ok.append(str(path))
        else:
            failed[Path(path).parent.name] = record
    return ok, failed


# -- the friction variants (Section 4.3) as jobs ---------------------------------------------------
def friction_variant_jobs(block: Mapping[str, Any] | None, parameter_sets: Mapping[str, Any],
                          overridable: Collection[str]) -> dict[str, dict[str, Any]]:
    """The friction variants of the config block ``continuation`` (its ``friction_variants``:
    ``{group: {base, title, variants: {name: overrides}}}``), flattened for the rules
    ``continue_variant`` and ``plot_variant_bifurcation``: ``{name: {group, base, base_spec,
    base_files, overrides}}`` (``base_files``: the base's parameter file, an input, if it is
    given by one).

    ``base`` must be one of the config's ``parameter_sets``; the overrides may only name the
    parameters ``overridable`` (:data:`stickslip.continuation.LOWER_FRICTION_KEYS`, passed in:
    this module imports no science); variant names must be unique and not a parameter set's
    (they are path components).
    """
    out: dict[str, dict[str, Any]] = {}
    for group, entry in dict((block or {}).get("friction_variants") or {}).items():
        base = entry.get("base")
        if base not in parameter_sets:
            raise ValueError(f"config: continuation.friction_variants.{group}.base = {base!r} "
                             f"is not one of the parameter sets {sorted(parameter_sets)}")
        spec = parameter_sets[base]
        files = [spec] if isinstance(spec, str) and spec not in BUILTIN_PARAMETER_SETS else []
        for name, overrides in dict(entry.get("variants") or {}).items():
            bad = set(overrides) - set(overridable)
            if bad:
                raise ValueError(f"config: continuation.friction_variants.{group}.variants."
                                 f"{name}: {sorted(bad)} are not lower-friction parameters "
                                 f"{list(overridable)}")
            if name in out or name in parameter_sets:
                raise ValueError(f"config: friction variant name {name!r} is used twice (also "
                                 "parameter set names are taken)")
            out[name] = {"group": group, "base": base, "base_spec": spec, "base_files": files,
                         "overrides": dict(overrides)}
    return out


def friction_variant_groups(block: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """``{group: {base, title, variants: [names]}}`` of the config block ``continuation``: one
    overlay figure of the report each (Figs. 10-11)."""
    return {group: {"base": entry["base"], "title": entry.get("title", group),
                    "variants": list(entry.get("variants") or {})}
            for group, entry in dict((block or {}).get("friction_variants") or {}).items()}


# -- the package sources a job depends on ---------------------------------------------------------
PACKAGE = "stickslip"
PACKAGE_DIR = Path(__file__).resolve().parent


def module_file(module: str, package_dir: Path = PACKAGE_DIR) -> Path | None:
    """The source file of the package module ``module`` (dotted, relative to the package:
    ``"report.style"``), or None if there is none."""
    base = package_dir.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def module_imports(path: str | Path, package_dir: Path = PACKAGE_DIR) -> set[str]:
    """The package modules (dotted, relative to the package) that the source file ``path``
    imports: absolute (``from stickslip.x import y``, ``import stickslip.x``) and relative
    imports, the latter resolved against the file's own subpackage (``from .html import x`` in
    ``report/style.py`` is ``report.html``); ``from p import m`` counts ``p.m`` if ``m`` is a
    module. Read from the source, nothing is imported."""
    path = Path(path)
    try:
        here = list(path.resolve().relative_to(package_dir).parts[:-1])
    except ValueError:  # a file outside the package (a workflow script)
        here = None
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name.removeprefix(PACKAGE + ".") for a in node.names
                         if a.name.startswith(PACKAGE + "."))
            continue
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level > 0:
            if here is None or node.level - 1 > len(here):
                continue
            base = here[:len(here) - (node.level - 1)] + (node.module or "").split(".")
        elif node.module == PACKAGE or (node.module or "").startswith(PACKAGE + "."):
            base = node.module.split(".")[1:]
        else:
            continue
        base = [part for part in base if part]
        if base:
            found.add(".".join(base))
        found.update(".".join([*base, a.name]) for a in node.names)
    return {m for m in found if module_file(m, package_dir) is not None}


def package_sources(modules: Iterable[str], package_dir: Path = PACKAGE_DIR) -> list[str]:
    """Source files of ``modules`` and of every package module they import, transitively,
    with the ``__init__.py`` of every package on the way (importing ``report.style`` runs
    ``report/__init__.py``) and this module (every script runs through it)."""
    todo = [*modules, "workflow"]
    files: set[Path] = {package_dir / "__init__.py"}
    seen: set[str] = set()
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        parts = module.split(".")
        todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))
        path = module_file(module, package_dir)
        if path is None:
            raise ValueError(f"module {PACKAGE}.{module} not found in {package_dir}")
        files.add(path)
        todo.extend(module_imports(path, package_dir))
    return sorted(str(f) for f in files)


def script_sources(script: str | Path, package_dir: Path = PACKAGE_DIR) -> list[str]:
    """:func:`package_sources` of the package modules a workflow script imports: the inputs
    that make its job rerun when the code it runs changes."""
    return package_sources(module_imports(script, package_dir), package_dir)
