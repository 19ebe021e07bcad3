"""Wall time of the whole pipeline on the shipped data, per rule, and of a rerun after adding
one condition; numba's compile measured apart.

In a fresh copy of the project's tracked files (no results, an empty numba cache):

1. **cold compile**: a fresh process compiles the kernel into the empty cache
   (``stickslip.simulate.warm_up``); every later process loads it from there;
2. **all conditions from clean**: ``snakemake --cores N``, the whole pipeline;
3. with ``--add-condition``: all but the last condition from clean, then the last one added and
   ``snakemake`` rerun (what a lab does after a measurement day).

Each run prints its wall time and the time per rule: the sum over the rule's jobs of their wall
times (from Snakemake's log: a job's start to its "Finished"), their number, the longest job,
and, for the rules with a ``benchmark:`` file, their CPU time. With ``--cores 2`` jobs overlap,
so the sum over rules exceeds the wall time.

Run: ``.venv/bin/python benchmarks/bench_pipeline.py [--cores 2] [--add-condition]
[--keep DIR]``. The figures
of issue [speed]: whole pipeline <= 120 s wall on 2 cores (compile excluded), cold compile
<= 20 s, rerun after adding a condition <= 60 s.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
_STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
_START = re.compile(r"^(?:local)?(?:rule|checkpoint) (\w+):$")
_JOBID = re.compile(r"^\s+jobid: (\d+)$")
_FINISHED = re.compile(r"^Finished jobid: (\d+)")


def _copy_project(target: Path) -> None:
    """The tracked files only: what a fresh clone holds."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True,
                           capture_output=True, text=True).stdout.split("\0")
    for rel in filter(None, files):
        src, dst = ROOT / rel, target / rel
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)


def workspace(keep: Path | None, prefix: str, data: str):
    """A fresh copy of the project in ``keep`` (or a temporary folder, returned to be kept
    alive), beside an empty numba cache and an empty folder ``data``:
    ``(temporary folder or None, (project, cache, data))``."""
    tmp = None if keep else tempfile.TemporaryDirectory(prefix=prefix)
    base = keep or Path(tmp.name)
    paths = base / "project", base / "numba_cache", base / data
    for p in paths:
        shutil.rmtree(p, ignore_errors=True)
        p.mkdir(parents=True)
    _copy_project(paths[0])
    return tmp, paths


def _env(work: Path, cache: Path) -> dict[str, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(work / "src"))
    env.pop("CI", None)
    return env


def cold_compile(work: Path, cache: Path) -> float:
    """Wall seconds of a fresh process's first kernel call with an empty cache."""
    code = ("import time; t = time.perf_counter(); from stickslip.simulate import warm_up; "
            "warm_up(); print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], cwd=work, env=_env(work, cache),
                         check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


def job_times(log_text: str) -> dict[str, list[float]]:
    """Rule -> wall seconds of each of its jobs, from a Snakemake log."""
    stamp: datetime | None = None
    pending_rule: str | None = None
    started: dict[str, tuple[str, datetime]] = {}
    out: dict[str, list[float]] = defaultdict(list)
    for line in log_text.splitlines():
        if m := _STAMP.match(line.strip()):
            stamp = datetime.strptime(" ".join(m.group(1).split()), "%a %b %d %H:%M:%S %Y")
        elif m := _START.match(line.strip()):
            pending_rule = m.group(1)
        elif (m := _JOBID.match(line)) and pending_rule and stamp:
            started[m.group(1)] = (pending_rule, stamp)
            pending_rule = None
        elif (m := _FINISHED.match(line.strip())) and stamp and m.group(1) in started:
            rule, t0 = started.pop(m.group(1))
            out[rule].append((stamp - t0).total_seconds())
    return dict(out)


def cpu_times(work: Path, since: float) -> dict[str, float]:
    """Rule -> CPU seconds of its jobs written since ``since`` (epoch), from the ``benchmark:``
    files of the rules that have one (``benchmarks/out/<rule>[/<condition>].tsv``)."""
    out: dict[str, float] = defaultdict(float)
    root = work / "benchmarks" / "out"
    for f in root.rglob("*.tsv") if root.is_dir() else ():
        if f.stat().st_mtime >= since:
            rule = f.relative_to(root).parts[0].removesuffix(".tsv")
            header, values = f.read_text().splitlines()[:2]
            row = dict(zip(header.split("\t"), values.split("\t"), strict=True))
            out[rule] += float(row["cpu_time"])
    return dict(out)


def run_pipeline(work: Path, cache: Path, raw: Path, cores: int, label: str) -> dict:
    """One ``snakemake`` run; its wall time and, per rule, the jobs' wall and CPU times."""
    since = time.time()
    start = time.perf_counter()
    proc = subprocess.run([str(SNAKEMAKE), "--cores", str(cores), "--config", f"raw={raw}"],
                          cwd=work, env=_env(work, cache), capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-4000:])
        raise SystemExit(f"{label}: snakemake failed ({proc.returncode})")
    rules = job_times(proc.stderr + proc.stdout)
    cpu = cpu_times(work, since)
    print(f"\n{label}: {wall:.1f} s wall, {sum(map(len, rules.values()))} jobs")
    print(f"  {'rule':34s} {'jobs':>4s} {'sum [s]':>9s} {'max [s]':>9s} {'cpu [s]':>9s}")
    for rule, times in sorted(rules.items(), key=lambda kv: -sum(kv[1])):
        cpu_text = f"{cpu[rule]:9.1f}" if rule in cpu else f"{'-':>9s}"
        print(f"  {rule:34s} {len(times):4d} {sum(times):9.1f} {max(times):9.1f} {cpu_text}")
    return {"wall_s": wall, "rules": {r: {"jobs": len(t), "sum_s": sum(t), "max_s": max(t),
                                          "cpu_s": cpu.get(r)} for r, t in rules.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it")
    parser.add_argument("--add-condition", action="store_true",
                        help="then also: all but the last condition from clean, and the rerun "
                        "after adding it")
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args()
    tmp, (work, cache, raw) = workspace(args.keep, "bench_pipeline_", "raw")
    conditions = sorted(p.name for p in (work / "data" / "raw").iterdir() if p.is_dir())
    figures: dict = {"cores": args.cores, "conditions": conditions}

    figures["cold_compile_s"] = cold_compile(work, cache)
    print(f"cold compile (empty cache, fresh process): {figures['cold_compile_s']:.1f} s")

    for name in conditions:
        (raw / name).symlink_to(work / "data" / "raw" / name)
    figures["from_clean"] = run_pipeline(work, cache, raw, args.cores,
                                         f"all {len(conditions)} conditions from clean")
    if args.add_condition:
        for out in ("results", "reports", "logs", "benchmarks/out"):
            shutil.rmtree(work / out, ignore_errors=True)
        (raw / conditions[-1]).unlink()
        figures["without_last"] = run_pipeline(work, cache, raw, args.cores,
                                               f"{len(conditions) - 1} conditions from clean")
        (raw / conditions[-1]).symlink_to(work / "data" / "raw" / conditions[-1])
        figures["add_one"] = run_pipeline(work, cache, raw, args.cores,
                                          f"rerun after adding {conditions[-1]}")
    print(f"\ncold compile {figures['cold_compile_s']:.1f} s (target <= 20 s)")
    print(f"whole pipeline from clean {figures['from_clean']['wall_s']:.1f} s wall on "
          f"{args.cores} cores, compile excluded (target <= 120 s)")
    if "add_one" in figures:
        print(f"rerun after adding one condition {figures['add_one']['wall_s']:.1f} s "
              "(target <= 60 s)")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()
