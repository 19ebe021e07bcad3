"""Cost against the number of conditions: the whole pipeline on 1, 2, 4 and 8 conditions.

The virtual set-up records 8 conditions with the shipped protocol and sensing
(``data/virtual_setup.yaml``): its five conditions, then the first three again under other
ids (so other noise). In a fresh copy of the project (bench_pipeline.py's), with the kernel
compiled once beforehand, the pipeline runs from clean on the first 1, 2, 4 and 8 of them.
Printed per run and per stage (the rules of each ``workflow/rules/<stage>.smk``): the sum of
the jobs' wall times and, where the rules have ``benchmark:`` files, their CPU time; then the
exponent ``b`` of ``cost ~ n^b`` fitted by least squares on the logarithms, for the whole
run's wall time and for each stage (1: linear in the conditions).

Run: ``.venv/bin/python benchmarks/bench_scaling.py [--counts 1 2 4 8] [--cores 2]
[--keep DIR]`` (about 20 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml
from bench_pipeline import ROOT, _env, cold_compile, run_pipeline, workspace


def rule_stages() -> dict[str, str]:
    """Rule -> the stem of the ``workflow/rules/*.smk`` file that defines it."""
    out = {}
    for smk in sorted((ROOT / "workflow" / "rules").glob("*.smk")):
        for name in re.findall(r"^(?:rule|checkpoint) (\w+):", smk.read_text(), re.M):
            out[name] = smk.stem
    return out


def spec_with(n: int) -> dict:
    """The shipped specification with its conditions cycled to ``n`` (repeats renamed)."""
    spec = yaml.safe_load((ROOT / "data" / "virtual_setup.yaml").read_text())
    base = spec["conditions"]
    spec["conditions"] = [dict(base[k % len(base)], id=base[k % len(base)]["id"]
                               + (f"_r{k // len(base)}" if k >= len(base) else ""))
                          for k in range(n)]
    return spec


def exponent(ns: list[int], costs: list[float]) -> float:
    return float(np.polyfit(np.log(ns), np.log(costs), 1)[0]) if len(ns) > 1 else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it")
    args = parser.parse_args()
    tmp, (work, cache, data) = workspace(args.keep, "bench_scaling_", "data")
    print(f"cold compile (not counted below): {cold_compile(work, cache):.1f} s", flush=True)
    spec_file = data / "spec.yaml"
    spec_file.write_text(yaml.safe_dump(spec_with(max(args.counts)), sort_keys=False))
    subprocess.run([sys.executable, "-m", "stickslip.rig", str(spec_file), "--out",
                    str(data / "all"), "--truth", str(data / "truth")], cwd=work,
                   env=_env(work, cache), check=True, capture_output=True)
    ids = [c["id"] for c in spec_with(max(args.counts))["conditions"]]
    stages = rule_stages()
    runs = []
    for n in sorted(args.counts):
        raw = data / f"first_{n}"
        raw.mkdir()
        for cid in ids[:n]:
            (raw / cid).symlink_to(data / "all" / cid)
        for out in ("results", "reports", "logs", "benchmarks/out", ".snakemake"):
            shutil.rmtree(work / out, ignore_errors=True)
        fig = run_pipeline(work, cache, raw, args.cores, f"{n} condition(s) from clean")
        wall_by, cpu_by = defaultdict(float), defaultdict(float)
        for rule, r in fig["rules"].items():
            stage = stages.get(rule, "other")
            wall_by[stage] += r["sum_s"]
            if r["cpu_s"] is not None:
                cpu_by[stage] += r["cpu_s"]
        runs.append((n, fig["wall_s"], dict(wall_by), dict(cpu_by)))

    ns = [n for n, *_ in runs]
    names = sorted({s for _, _, w, _ in runs for s in w})
    print(f"\n{'conditions':>10s} {'wall [s]':>9s}  " + "  ".join(f"{s:>14s}" for s in names))
    for n, wall, w, c in runs:
        cells = [f"{w.get(s, 0.0):6.1f}/{c[s]:6.1f}" if s in c else f"{w.get(s, 0.0):6.1f}/     -"
                 for s in names]
        print(f"{n:10d} {wall:9.1f}  " + "  ".join(f"{x:>14s}" for x in cells))
    print("(per stage: the sum of the jobs' wall times / their CPU time where the rules have "
          "benchmark files, s)")
    print(f"\nexponent b of cost ~ n^b: whole run (wall) {exponent(ns, [r[1] for r in runs]):.2f}")
    for s in names:
        wall = [r[2].get(s, 0.0) for r in runs]
        if min(wall) > 0:
            line = f"  {s:14s} jobs' wall {exponent(ns, wall):5.2f}"
            cpu = [r[3].get(s, 0.0) for r in runs]
            if min(cpu) > 0:
                line += f"   CPU {exponent(ns, cpu):5.2f}"
            print(line)


if __name__ == "__main__":
    main()
