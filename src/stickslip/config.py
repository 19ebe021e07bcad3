"""Checks of the workflow's configuration that its JSON Schema cannot express.

``workflow/schemas/config.schema.yaml`` checks each key on its own (type, bounds, names).
:func:`check_config`, which ``workflow/rules/common.smk`` calls when the workflow starts (after
the schema has filled in the defaults), checks what involves several keys or the file system,
so that a configuration that cannot work stops the run before any job starts, with every key
to fix named at once:

- ``amplifier.u_min < amplifier.u_max``;
- each of ``parameter_sets``: a built-in set, an existing parameter file, or a mapping that
  resolves (:func:`stickslip.model.parameter_set`);
- ``loader``: its keys as the ingest jobs will read them (:class:`stickslip.logs.LoaderSettings`,
  with ``u_range`` from ``amplifier``);
- ``continuation``: ``u_min < u_max``; ``u_step <= u_max - u_min`` (else the diagram has one
  voltage); ``ds_min <= ds_max`` (else every branch is given up at its first step); each of
  ``seeds`` and ``amplitude_voltages`` inside ``[u_min, u_max]`` (the continuation skips a seed
  outside without a word, and no orbit exists to compare an amplitude outside);
- ``experiment.timeseries_u_c`` inside the amplifier's range (no run can be at another voltage).

Each rule of a block is checked only when the block's own keys are sound (``u_min < u_max``
before the seeds), so that one mistake gives one message.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .logs import LoaderSettings, g6
from .model import PARAMETER_SETS, parameter_set

__all__ = ["PARAMETER_FILE_SUFFIXES", "check_config", "config_problems"]

#: Endings of a parameter set given by its file.
PARAMETER_FILE_SUFFIXES = (".yaml", ".yml", ".json")


def check_config(cfg: Mapping[str, Any], cwd: str | Path | None = None) -> None:
    """Raise ``ValueError`` listing every problem of :func:`config_problems`, one line each
    (``config: <key> ...: <what to do>``); return None for a sound configuration."""
    problems = config_problems(cfg, cwd)
    if problems:
        raise ValueError("\n".join(f"config: {p}" for p in problems))


def config_problems(cfg: Mapping[str, Any], cwd: str | Path | None = None) -> list[str]:
    """The problems of ``cfg`` (validated against the schema, defaults filled in) that the
    schema cannot express; each names its key and says what to do. Relative parameter files
    are looked up in ``cwd`` (default: the working directory, as Snakemake does)."""
    base = Path.cwd() if cwd is None else Path(cwd)
    problems: list[str] = []
    amp = cfg["amplifier"]
    amp_ok = amp["u_min"] < amp["u_max"]
    if not amp_ok:
        problems.append(
            f"amplifier.u_min ({g6(amp['u_min'])} V) must be below amplifier.u_max "
            f"({g6(amp['u_max'])} V): they are the amplifier's input range")
    problems += _parameter_set_problems(cfg["parameter_sets"], base)
    problems += _loader_problems(cfg.get("loader") or {}, amp if amp_ok else None)
    problems += _continuation_problems(cfg.get("continuation") or {})
    if amp_ok:
        problems += _inside("experiment.timeseries_u_c",
                            (cfg.get("experiment") or {}).get("timeseries_u_c") or [],
                            amp["u_min"], amp["u_max"], "the amplifier's range "
                            "[amplifier.u_min, amplifier.u_max]", "choose measured voltages")
    return problems


def _parameter_set_problems(sets: Mapping[str, Any], base: Path) -> list[str]:
    problems = []
    for name, spec in sets.items():
        if isinstance(spec, str):
            if spec not in PARAMETER_SETS and not spec.endswith(PARAMETER_FILE_SUFFIXES):
                problems.append(
                    f"parameter_sets.{name} = {spec!r} is neither a built-in parameter set "
                    f"({', '.join(PARAMETER_SETS)}) nor a parameter file "
                    f"({', '.join(PARAMETER_FILE_SUFFIXES)})")
            # A missing file is an error now: a job whose input cannot be made is otherwise
            # dropped silently when its output exists, leaving a stale report. Files under
            # results/ may be made by a rule (an identified parameter set).
            elif (spec not in PARAMETER_SETS and not spec.startswith("results/")
                  and not (base / spec).is_file()):
                problems.append(
                    f"parameter_sets.{name}: parameter file {spec!r} not found (paths are "
                    f"relative to the working directory {base})")
        else:
            # A mapping is resolved now, so that an impossible set fails before any job runs.
            try:
                parameter_set(spec, name=name)
            except ValueError as err:
                problems.append(f"parameter_sets.{name}: {err}")
    return problems


def _loader_problems(block: Mapping[str, Any], amp: Mapping[str, Any] | None) -> list[str]:
    # With a broken amplifier range (reported above) any valid range checks the other keys.
    u_range = [amp["u_min"], amp["u_max"]] if amp is not None else [-1.0, 1.0]
    try:
        LoaderSettings.from_mapping({**block, "u_range": u_range})
    except ValueError as err:  # its messages name the key ("loader setting 'gap_factor' ...")
        return [str(err)]
    return []


def _continuation_problems(block: Mapping[str, Any]) -> list[str]:
    """The block's cross-key rules (keys the schema fills in; an absent key is not checked)."""
    if "u_min" not in block or "u_max" not in block:
        return []
    lo, hi = block["u_min"], block["u_max"]
    if not lo < hi:
        return [f"continuation.u_min ({g6(lo)} V) must be below continuation.u_max "
                f"({g6(hi)} V): they are the voltage range of the bifurcation diagrams"]
    problems = []
    step = block.get("u_step", 0.0)
    if step > hi - lo:
        problems.append(
            f"continuation.u_step ({g6(step)} V) is larger than the range continuation.u_max - "
            f"continuation.u_min ({g6(hi - lo)} V): the diagram would have one voltage; lower "
            "u_step or widen the range")
    ds_min, ds_max = block.get("ds_min", 0.0), block.get("ds_max", math.inf)
    if ds_min > ds_max:
        problems.append(
            f"continuation.ds_min ({g6(ds_min)}) is larger than continuation.ds_max "
            f"({g6(ds_max)}): every branch would be given up at its first step; lower ds_min")
    where = "[continuation.u_min, continuation.u_max]"
    problems += _inside("continuation.seeds", block.get("seeds") or [], lo, hi, where,
                        "the continuation would skip it without a word: move it inside or "
                        "remove it (seeds: [] for none)")
    problems += _inside("continuation.amplitude_voltages", block.get("amplitude_voltages") or [],
                        lo, hi, where, "no orbit is computed there to compare: move it inside "
                        "or remove it")
    return problems


def _inside(key: str, values: list[Any], lo: float, hi: float, where: str, fix: str
            ) -> list[str]:
    """One problem per value of the list ``key`` outside ``[lo, hi]``."""
    return [f"{key}[{i}] = {g6(v)} V is outside {where} = [{g6(lo)}, {g6(hi)}] V; {fix}"
            for i, v in enumerate(values) if not lo <= v <= hi]
