"""Speed and accuracy of the bifurcation analysis against a brute-force simulation sweep.

The case of issue [continuation]: the whole nominal diagram (Table 1; every branch and every
labelled point A-E, ``stickslip.continuation.bifurcation_diagram`` with the default settings,
``u_step = 0.01 V``), on one core, against a brute-force sweep that gives the *stable* branches
at the same voltages by long simulations with ``scipy.integrate.solve_ivp`` (the event-driven
reference implementation, ``method="solve_ivp"``), run side by side in one process:

- the stable stick-slip orbits (p2): a quasi-static up-sweep over the continuation's voltages,
  each run from where the previous one ended, until the last two periods and maxima of
  ``omega_l`` agree to 1e-6;
- the stable equilibria (e2, e4) on the continuation's grid: sweeps from the ends of their
  ranges until ``omega_l`` is constant to 1e-6, and the equilibrium set (e1) from rest;
- the fold E: an up-sweep with adaptive steps to a width of 1e-4 V (the accuracy target).

The same sweep with the compiled kernel is timed too, for information. The accuracy of E is the
difference to a continuation with tolerances 100 times tighter. Numba's compile cost is paid
before the timings (as in ``bench_simulate.py``).

Run: ``.venv/bin/python benchmarks/bench_continuation.py`` (``--quick``: every 10th voltage
of the sweep, for a fast look; the ratio is then extrapolated).
"""

import argparse
import json
import time

import numpy as np
from bench_simulate import best_of  # benchmarks/ is on the path when run as a script

from stickslip.continuation import (
    ContinuationSettings,
    bifurcation_diagram,
    brute_force_fold,
    brute_force_sweep,
)
from stickslip.model import NOMINAL
from stickslip.results import KIND_EQUILIBRIUM, KIND_EQUILIBRIUM_SET, KIND_PERIODIC
from stickslip.simulate import warm_up


def brute_force(table, points, method: str, every: int = 1) -> dict:
    """The stable branches of ``table`` by simulation (see the module docstring)."""
    opts = {"method": method, "tol": 1e-6}
    out: dict = {}
    start = time.perf_counter()
    stable = table[(table.kind == KIND_PERIODIC) & table.stable & (table.stick_fraction > 0)]
    u_orbits = np.sort(stable.u_c.to_numpy())[::every]
    orbits = brute_force_sweep(NOMINAL, u_orbits, start="previous", **opts)
    eq = table[(table.kind == KIND_EQUILIBRIUM) & table.stable]
    B, C = points["B"]["u_c"], points["C"]["u_c"]
    e2 = np.unique(eq.u_c[eq.u_c < B].to_numpy())[::every]
    e4 = np.unique(eq.u_c[eq.u_c > C].to_numpy())[::-1][::every]  # downwards from u_max
    from stickslip.simulate import State

    spun = State(alpha=-0.3, omega_u=e4[0] * 1.5, omega_l=e4[0] * 1.5)
    sweep_e4 = brute_force_sweep(NOMINAL, e4, start="previous", initial=spun, **opts)
    sweep_e2 = brute_force_sweep(NOMINAL, e2, start="previous", **opts)
    e1 = np.unique(table.u_c[table.kind == KIND_EQUILIBRIUM_SET].to_numpy())[::every]
    sweep_e1 = brute_force_sweep(NOMINAL, e1, start="rest", **opts)
    out["sweep_seconds"] = time.perf_counter() - start
    fold = brute_force_fold(NOMINAL, 3.80, 3.86, width=1e-4, **opts)
    out["seconds"] = time.perf_counter() - start
    out["fold_seconds"] = out["seconds"] - out["sweep_seconds"]
    out["runs"] = len(u_orbits) + len(e4) + len(e2) + len(e1)
    out["simulated_seconds"] = float(sum(df.t_simulated.sum() for df in (
        orbits, sweep_e4, sweep_e2, sweep_e1)))
    ok = orbits.regime == "stick_slip"
    ref = stable.sort_values("u_c").iloc[::every]
    out["orbits_found"] = int(ok.sum())
    out["orbits"] = len(u_orbits)
    out["max_rel_error_period"] = float(np.max(np.abs(
        orbits.period[ok].to_numpy() / ref.period.to_numpy()[ok.to_numpy()] - 1)))
    out["max_rel_error_omega_max"] = float(np.max(np.abs(
        orbits.omega_max[ok].to_numpy() / ref.omega_max.to_numpy()[ok.to_numpy()] - 1)))
    out["equilibria_found"] = int((sweep_e4.regime == "equilibrium").sum()
                                  + (sweep_e2.regime == "equilibrium").sum())
    out["equilibrium_set_found"] = int((sweep_e1.regime == "stuck").sum())
    out["E_bracket"] = list(fold)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs of the continuation")
    parser.add_argument("--quick", action="store_true",
                        help="brute force on every 10th voltage only (ratio extrapolated)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    every = 10 if args.quick else 1

    compile_s = warm_up()
    bifurcation_diagram(NOMINAL, ContinuationSettings(u_max=0.5, u_step=0.05, seeds=()))

    t_cont, diagram = best_of(args.repeats, lambda: bifurcation_diagram(NOMINAL))
    table, points = diagram.table, diagram.points
    tight = ContinuationSettings(rtol=1e-13, atol=1e-15, newton_tol=1e-10)
    t_ref, reference = best_of(1, lambda: bifurcation_diagram(NOMINAL, tight))
    E, E_ref = points["E"]["u_c"], reference.points["E"]["u_c"]

    kernel = brute_force(table, points, "dop853", every)
    reference_bf = brute_force(table, points, "solve_ivp", every)
    def total(bf):  # --quick: the sweep's cost scales with the number of voltages
        return bf["sweep_seconds"] * every + bf["fold_seconds"]

    bf_seconds = total(reference_bf)
    figures = {
        "continuation_s": t_cont,
        "continuation_map_evaluations": points["statistics"]["map_evaluations"],
        "continuation_rows": len(table),
        "continuation_orbits": points["statistics"]["orbits"],
        "points": {k: {"u_c": points[k]["u_c"], "omega_l": points[k]["omega_l"],
                       "type": points[k]["type"]} for k in "ABCDE"},
        "E_V": E,
        "E_reference_V": E_ref,
        "E_error_V": abs(E - E_ref),
        "reference_continuation_s": t_ref,
        "brute_force_solve_ivp": reference_bf,
        "brute_force_solve_ivp_s": bf_seconds,
        "brute_force_kernel": kernel,
        "speed_up_vs_solve_ivp": bf_seconds / t_cont,
        "speed_up_vs_kernel_sweep": total(kernel) / t_cont,
        "numba_warm_up_s": compile_s,
        "quick": args.quick,
    }
    print("case: the nominal bifurcation diagram (Table 1), u_c in [0, 6] V, u_step 0.01 V")
    print(f"continuation, whole diagram (best of {args.repeats})  {t_cont:8.3f} s   "
          f"{len(table)} rows, {points['statistics']['orbits']} orbits, "
          f"{points['statistics']['map_evaluations']} return-map evaluations")
    for k in "ABCDE":
        print(f"  {k}: u_c = {points[k]['u_c']:.7f} V, omega_l = {points[k]['omega_l']:.6f} "
              f"rad/s  ({points[k]['type']})")
    print(f"E: {E:.9f} V, with tolerances x100 tighter {E_ref:.9f} V: error "
          f"{abs(E - E_ref):.1e} V  ({t_ref:.2f} s)")
    for name, bf in (("solve_ivp", reference_bf), ("compiled kernel", kernel)):
        note = f" (sweep x{every} extrapolated)" if every > 1 else ""
        print(f"brute-force sweep, {name:15s}  {total(bf):8.2f} s{note}   {bf['runs']} runs, "
              f"{bf['simulated_seconds']:.0f} s simulated; orbits found "
              f"{bf['orbits_found']}/{bf['orbits']} (period within "
              f"{bf['max_rel_error_period']:.1e}, max omega_l within "
              f"{bf['max_rel_error_omega_max']:.1e}); E in [{bf['E_bracket'][0]:.5f}, "
              f"{bf['E_bracket'][1]:.5f}] V ({bf['fold_seconds']:.1f} s of it)")
    print(f"speed-up over the solve_ivp sweep   {figures['speed_up_vs_solve_ivp']:8.1f} x")
    print(f"speed-up over the kernel sweep      {figures['speed_up_vs_kernel_sweep']:8.1f} x")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
