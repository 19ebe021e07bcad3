"""Writers of the format with deterministic bytes (fixed float formatting; gzip with
``mtime=0`` and no file name in the header), so that a virtual set-up
(:mod:`stickslip.rig`) can produce data that the loader reads back."""

from __future__ import annotations

import csv
import gzip
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from .condition import ConditionInfo, Run
from .vocabulary import CONDITION_FILE, MANIFEST_COLUMNS, MANIFEST_FILE

__all__ = ["write_condition", "write_run_csv"]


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
        **({"angle_zero": info.angle_zero} if info.angle_zero else {}),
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
