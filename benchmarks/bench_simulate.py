"""Speed of the event-driven simulator against a straightforward solve_ivp implementation.

The case of issue [core]: 200 s at u_c = 1.0 V with the nominal set (Table 1), a stick-slip
limit cycle, rtol = 1e-9 (atol = 1e-12), from rest. Both implementations run the same model and
mode logic (``stickslip.simulate`` with ``method="dop853"`` and ``method="solve_ivp"``) side by
side in one process. Numba's compile cost is measured apart, in fresh processes: once with an
empty cache directory (cold compile) and once with the on-disk cache (cache load), each as wall
time and as the process's CPU time (steadier on a shared machine).

Run: ``make bench`` (or ``.venv/bin/python benchmarks/bench_simulate.py``).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from stickslip.model import NOMINAL
from stickslip.simulate import simulate, warm_up

CASE = {"u_c": 1.0, "t_end": 200.0, "rtol": 1e-9, "atol": 1e-12}
_FIRST_CALL = "import time; t=time.perf_counter(); from stickslip.simulate import warm_up; " \
              "warm_up(); print(time.perf_counter()-t)"


def _first_call_seconds(cache_dir: str | None) -> tuple[float, float]:
    """Wall time of a fresh process's first kernel call [s], and the process's CPU time [s]."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                         capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return float(out.stdout.strip().splitlines()[-1]), cpu


def best_of(n: int, fn):
    """Shortest wall time of ``n`` calls of ``fn`` [s], and its last result."""
    best, result = np.inf, None
    for _ in range(n):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="runs of the compiled kernel")
    parser.add_argument("--reference-repeats", type=int, default=3, help="runs of solve_ivp")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as empty_cache:
        cold, cold_cpu = _first_call_seconds(empty_cache)
    warm_up()
    cached, cached_cpu = _first_call_seconds(None)

    t_span = np.array([0.0, CASE["t_end"]])
    t_dense = np.linspace(0.0, CASE["t_end"], 200_001)  # 1 kHz samples

    def run(method, t_eval):
        return simulate(NOMINAL, CASE["u_c"], t_eval, rtol=CASE["rtol"], atol=CASE["atol"],
                        method=method)

    t_fast, fast = best_of(args.repeats, lambda: run("dop853", t_span))
    t_fast_dense, _ = best_of(max(3, args.repeats // 5), lambda: run("dop853", t_dense))
    t_ref, ref = best_of(args.reference_repeats, lambda: run("solve_ivp", t_span))

    switches_agree = len(fast.switches) == len(ref.switches)
    dt_switch = (float(np.max(np.abs(fast.switches.t.to_numpy() - ref.switches.t.to_numpy())))
                 if switches_agree else float("nan"))
    figures = {
        "case": CASE,
        "numba_cold_compile_s": cold,
        "numba_cold_compile_cpu_s": cold_cpu,
        "numba_cache_load_s": cached,
        "numba_cache_load_cpu_s": cached_cpu,
        "kernel_s": t_fast,
        "kernel_1kHz_output_s": t_fast_dense,
        "solve_ivp_s": t_ref,
        "speed_up": t_ref / t_fast,
        "kernel_steps": fast.n_steps,
        "kernel_rejected_steps": fast.n_rejected,
        "kernel_rhs_evaluations": fast.n_rhs,
        "solve_ivp_steps": ref.n_steps,
        "solve_ivp_rhs_evaluations": ref.n_rhs,
        "mode_switches": len(fast.switches),
        "max_switch_time_difference_s": dt_switch,
    }
    print(f"case: 200 s at u_c = {CASE['u_c']} V, nominal set, rtol {CASE['rtol']:g}, "
          f"atol {CASE['atol']:g}, from rest ({len(fast.switches)} mode switches)")
    print(f"numba compile (cold, empty cache)   {cold:9.3f} s   (once per machine; "
          f"CPU {cold_cpu:.1f} s)")
    print(f"numba cache load (fresh process)    {cached:9.3f} s   (once per process; "
          f"CPU {cached_cpu:.1f} s)")
    print(f"compiled kernel (best of {args.repeats:3d})       {t_fast * 1e3:9.3f} ms  "
          f"{fast.n_steps} steps, {fast.n_rejected} rejected, {fast.n_rhs} rhs evaluations")
    print(f"  same, 200,001 samples at 1 kHz    {t_fast_dense * 1e3:9.3f} ms")
    print(f"solve_ivp DOP853 (best of {args.reference_repeats:2d})        {t_ref * 1e3:9.3f} ms  "
          f"{ref.n_steps} steps, {ref.n_rhs} rhs evaluations")
    print(f"speed-up                            {t_ref / t_fast:9.1f} x")
    print(f"largest switch-time difference      {dt_switch:9.2e} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
