"""Stage 2's optimiser: the project's Levenberg-Marquardt against scipy's least_squares (trf).

Both minimise the same multiple-shooting problem (:func:`stickslip.identify.output_error.
shooting_problem`) from the same start (stage 1's estimates), with the same finite-difference
Jacobian (one simulation per column group and segment): scipy gets it as a sparse matrix (each
segment's rows touch its condition's parameters and its own initial-state corrections only),
with the parameters' bounds, ``x_scale="jac"`` and the sparse trust-region solver (lsmr). The
project's method eliminates each segment's corrections exactly (Schur complement) instead.

Datasets: the shipped data (five conditions fitted jointly; the model lacks the hidden
frictional memory) and rig data without a hidden effect (one condition per seed). Printed per
dataset and method: wall time, segment simulations, iterations, final cost, why it stopped, and
the largest difference of the model parameters from the project's result in its standard errors.
scipy runs twice: with its cost test at the project's ``min_relative_decrease`` and at its
default (1e-8); at most ``2 max_iterations`` function evaluations either way.

Run: ``.venv/bin/python benchmarks/bench_optimizer.py [--seeds N] [--skip-shipped]``.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.optimize import least_squares

from stickslip.identify import IdentificationSettings, prepare_run
from stickslip.identify import output_error as oe
from stickslip.identify.equation_error import fit_equation_error
from stickslip.logs import Condition, ConditionInfo, load_condition
from stickslip.model import NOMINAL
from stickslip.rig import ConditionSpec, Effect, Protocol, Sensing, record_condition

ROOT = Path(__file__).resolve().parents[1]
PROTOCOL = Protocol(staircase_dwell_s=10.0, constant_u=(0.6, 1.5), constant_duration_s=30.0,
                    steady_u_c=(0.3, 0.9, 1.5, 2.1, 2.7, 3.4, 4.3), steady_duration_s=40.0)


class Counted:
    """Counts the segment simulations (the cost that matters)."""

    def __init__(self):
        self.n = 0
        self.inner = oe.simulate_segment

    def __call__(self, *args, **kwargs):
        self.n += 1
        return self.inner(*args, **kwargs)


def problem_of(conditions, settings):
    names = [c.id for c in conditions]
    runs = [prepare_run(c.id, r, settings) for c in conditions for r in c.runs]
    known = [{k: float(v) for k, v in c.info.known.items()} for c in conditions]
    ee = fit_equation_error(runs, names, known, settings)
    return oe.shooting_problem(runs, names, {n: i for i, n in enumerate(names)}, known, ee,
                               settings)


def with_scipy(P, settings, ftol):
    """least_squares(trf) on (g, d) with the problem's Jacobian as a sparse matrix."""
    n_g = P.lay.size
    offsets = np.concatenate([[0], np.cumsum(P.n_d)]) + n_g

    def split(x):
        return x[:n_g], [x[offsets[i]:offsets[i + 1]] for i in range(len(P.n_d))]

    last = {}

    def fun(x):
        g, d = split(x)
        r = P.residuals(g, d)
        last["x"], last["r"] = x.copy(), r
        return np.concatenate(r)

    def jac(x):
        g, d = split(x)
        r = last["r"] if np.array_equal(last.get("x"), x) else P.residuals(g, d)
        A, B = P.jacobians(g, d, r)
        blocks = []
        for i, (Ai, Bi) in enumerate(zip(A, B, strict=True)):
            right = sp.csr_matrix((Bi.ravel(), (np.repeat(np.arange(Bi.shape[0]), Bi.shape[1]),
                                                np.tile(offsets[i] + np.arange(Bi.shape[1]),
                                                        Bi.shape[0]))),
                                  shape=(Bi.shape[0], offsets[-1]))
            blocks.append(sp.csr_matrix(np.hstack([Ai, np.zeros((Ai.shape[0],
                                                                 offsets[-1] - n_g))])) + right)
        return sp.vstack(blocks, format="csr")

    x0 = np.concatenate([P.g0, np.zeros(offsets[-1] - n_g)])
    lb = np.concatenate([P.lb, np.full(offsets[-1] - n_g, -np.inf)])
    ub = np.concatenate([P.ub, np.full(offsets[-1] - n_g, np.inf)])
    opt = least_squares(fun, np.clip(x0, lb, ub), jac=jac, bounds=(lb, ub), method="trf",
                        tr_solver="lsmr", x_scale="jac", ftol=ftol, xtol=1e-10, gtol=1e-10,
                        max_nfev=2 * settings.max_iterations)
    g, _ = split(opt.x)
    return g, 0.5 * float(opt.fun @ opt.fun), opt.njev, opt.message


def compare(label, conditions, settings, rows):
    P = problem_of(conditions, settings)
    counter = Counted()
    oe.simulate_segment = counter
    try:
        start = time.perf_counter()
        m = oe.levenberg_marquardt(P, settings)
        t_lm, n_lm = time.perf_counter() - start, counter.n
        # The project's standard errors at its optimum (Jacobian, corrections eliminated).
        A, B = m.jacobians if m.jacobians is not None else P.jacobians(m.g, m.d, m.r, m.central)
        S = sum(Ai.T @ Ai - (Ai.T @ Bi) @ np.linalg.pinv(Bi.T @ Bi) @ (Bi.T @ Ai)
                for Ai, Bi in zip(A, B, strict=True))
        se = np.sqrt(np.clip(np.diag(2.0 * oe._cost(m.r) / m.dof * np.linalg.pinv(S)),
                             1e-300, None))
        rows.append({"dataset": label, "method": "project LM", "seconds": t_lm,
                     "simulations": n_lm, "iterations": m.n_iter, "cost": oe._cost(m.r),
                     "max_diff_se": 0.0,
                     "stopped": f"{m.stop.kind} (Gauss-Newton step {m.gn_step_se:.2g} SE)"})
        # scipy's cost test at the project's min_relative_decrease, then at its default.
        for ftol in (settings.min_relative_decrease, 1e-8):
            counter.n = 0
            start = time.perf_counter()
            g, cost, njev, message = with_scipy(P, settings, ftol)
            rows.append({"dataset": label, "method": f"scipy trf ftol={ftol:g}",
                         "seconds": time.perf_counter() - start, "simulations": counter.n,
                         "iterations": njev, "cost": cost,
                         "max_diff_se": float(np.max(np.abs(g - m.g) / se)), "stopped": message})
    finally:
        oe.simulate_segment = counter.inner
    for row in rows[-3:]:
        print(f"{row['dataset']:16s} {row['method']:18s} {row['seconds']:7.1f} s "
              f"{row['simulations']:7d} simulations {row['iterations']:3d} iterations "
              f"cost {row['cost']:.6g}  {row['max_diff_se']:.2g} SE  {row['stopped']}",
              flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--skip-shipped", action="store_true")
    args = parser.parse_args()
    settings = IdentificationSettings()
    rows: list[dict] = []
    if not args.skip_shipped:
        raw = ROOT / "data" / "raw"
        conditions = [load_condition(p, u_range=(-10.0, 10.0))
                      for p in sorted(raw.iterdir()) if p.is_dir()]
        compare("shipped (joint)", conditions, settings, rows)
    for seed in range(1, args.seeds + 1):
        info = ConditionInfo(id=f"table1_{seed}", normal_force_N=20.5,
                             temperature_C=(25.0, 30.0), lubricant="ondina oil 68",
                             known={"k_m": NOMINAL.k_m})
        runs = record_condition(ConditionSpec(info, NOMINAL, Effect()), Sensing(), PROTOCOL, seed)
        compare(f"rig seed {seed}", [Condition(info, tuple(r.run for r in runs))], settings,
                rows)
    pd.set_option("display.width", 160)
    print()
    print(pd.DataFrame(rows).drop(columns="stopped").to_string(
        index=False, float_format=lambda x: f"{x:.4g}"))


if __name__ == "__main__":
    main()
