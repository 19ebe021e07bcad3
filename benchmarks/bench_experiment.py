"""The experimental bifurcation diagram on protocol variants of other labs, against the truth.

For a few friction sets (Table 1 and lower normal forces, from ``data/virtual_setup.yaml``) and
protocol variants (the shipped one; another lab's: positive voltages only, 30 s after each step,
8000 counts/rev, 500 Hz, no ``started_at``; a coarse one: 500 counts/rev, 100 Hz, 20 s; a noisy
one: 20 mV amplifier noise, 30 s), records a condition on the virtual set-up without a hidden
effect, analyses every steady-state run (:func:`stickslip.experiment.analyse_condition`) and
prints per variant: runs, % not settled, % extrapolated, and misclassified runs.

The ground truth is computed independently of the analysis: the noiseless true model, started as
the run was (from rest, or after the spin-up) at the run's DAC-quantised voltages, simulated until
it has settled to 1e-6 (:func:`stickslip.continuation.steady_state`, up to 3000 s, i.e. 100 times
the shortest record). It is checked against the model's stability: above the fold E
(:func:`stickslip.continuation.bifurcation_diagram`) only the equilibrium is stable, between the
Hopf points B and C (:func:`stickslip.thresholds.compute_thresholds`) only a limit cycle; between
C and E the start decides. A run is *misclassified* when it settled (extrapolated or not) in
another regime than the truth; for equilibria the error of ``omega_mean`` against the truth is
printed in units of the run's velocity resolution.

The decay rate of each extrapolated equilibrium is compared with -Re lambda of the true
model's linearisation (:func:`stickslip.thresholds.jacobian`) at the true equilibrium, in its
stated standard errors.

Run: ``.venv/bin/python benchmarks/bench_experiment.py [--quick] [--seed N]`` (2-4 min on two
shared cores; ``--quick``: Table 1 on 8 voltages, under 1 min).
"""

import argparse
import time
from dataclasses import replace

import numpy as np
import pandas as pd

from stickslip.continuation import bifurcation_diagram, steady_state
from stickslip.experiment import analyse_condition
from stickslip.logs import Condition, ConditionInfo
from stickslip.model import NOMINAL
from stickslip.rig import ConditionSpec, Effect, Protocol, Sensing, record_condition
from stickslip.simulate import VoltageSchedule, simulate
from stickslip.thresholds import compute_thresholds, jacobian

#: Lower-disc friction of data/virtual_setup.yaml (eq. 4).
FRICTION_SETS = {
    "table1": NOMINAL,
    "F18N": NOMINAL.replace(T_sl=0.2450, T_cl=0.0450, omega_sl=1.2000, delta_sl=2.0000,
                            b_l=0.0125),
    "F12.2N": NOMINAL.replace(T_sl=0.1700, T_cl=0.0400, omega_sl=0.8500, delta_sl=1.9000,
                              b_l=0.0165),
}
SHIPPED_GRID = (0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.4, 3.8, 4.3, 5.0)
WIDE_GRID = (0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.4, 3.8, 4.3, 5.0, 6.0, 8.0)
#: Identification runs are not analysed here: a single short staircase step keeps them cheap.
_ID = {"staircase_levels": (0.5,), "staircase_dwell_s": 2.0, "constant_u": ()}
VARIANTS = {
    "shipped (2000 counts, 200 Hz, 60 s)": (
        Sensing(), Protocol(**_ID, steady_u_c=SHIPPED_GRID, steady_duration_s=60.0)),
    "positive-only (8000 counts, 500 Hz, 30 s)": (
        Sensing(counts_per_rev_upper=8000, counts_per_rev_lower=8000, sample_rate_Hz=500.0,
                log_started_at=False),
        Protocol(**_ID, negative_staircase=False, steady_u_c=WIDE_GRID, steady_duration_s=30.0)),
    "coarse (500 counts, 100 Hz, 20 s)": (
        Sensing(counts_per_rev_upper=500, counts_per_rev_lower=500, sample_rate_Hz=100.0),
        Protocol(**_ID, negative_staircase=False, steady_u_c=WIDE_GRID, steady_duration_s=20.0)),
    "noisy (20 mV, 2000 counts, 200 Hz, 30 s)": (
        Sensing(u_noise_V=0.02, log_started_at=False),
        Protocol(**_ID, negative_staircase=False, steady_u_c=WIDE_GRID, steady_duration_s=30.0)),
}
QUICK_SETS = ("table1",)
QUICK_GRID = (0.6, 1.5, 2.1, 3.0, 3.8, 4.3, 6.0, 8.0)


def model_points(params) -> tuple[float, float, float]:
    """u_h1 (B), u_h2 (C) and the fold E [V] of the true model (E: nan if absent)."""
    th = compute_thresholds(params)
    e = bifurcation_diagram(params).points["E"]["u_c"]
    return float(th.u_h1.value), float(th.u_h2.value), float("nan") if e is None else float(e)


_TRUTH: dict[tuple, tuple[str, float]] = {}


def truth(name: str, params, u_c: float, start: str, sensing: Sensing, protocol: Protocol
          ) -> tuple[str, float]:
    """Regime and mean lower-disc velocity the noiseless true model settles to from the run's
    start (the run's schedule, DAC-quantised)."""

    def dac(v: float) -> float:
        return float(np.round(v / sensing.u_quantum) * sensing.u_quantum)

    key = (name, dac(u_c), start, dac(protocol.spin_up_u), protocol.spin_up_s)
    if key not in _TRUTH:
        initial = None
        if start == "spun_up":
            spin = simulate(params, VoltageSchedule.steps([0.0], [dac(protocol.spin_up_u)]),
                            np.linspace(0.0, protocol.spin_up_s, 201))
            initial = spin.final_state
        ss = steady_state(params, dac(u_c), initial, rtol=1e-9, atol=1e-12, tol=1e-6)
        _TRUTH[key] = (ss.regime, ss.omega_mean)
    return _TRUTH[key]


def expected_by_model(u_c: float, points: tuple[float, float, float]) -> str:
    """What the model's stability alone says: 'equilibrium' above E, 'vibrating' between B and C,
    '' where the start decides (or below B)."""
    u_h1, u_h2, e = points
    if np.isfinite(e) and u_c > e:
        return "equilibrium"
    if u_h1 < u_c < u_h2:
        return "vibrating"
    return ""


def run_variant(label: str, sensing: Sensing, protocol: Protocol, sets: dict, points: dict,
                seed: int) -> pd.DataFrame:
    rows = []
    for name, params in sets.items():
        info = ConditionInfo(id=f"{name}", normal_force_N=20.5, temperature_C=(25.0, 30.0),
                             lubricant="ondina oil 68", known={"k_m": params.k_m})
        t0 = time.perf_counter()
        runs = record_condition(ConditionSpec(info, params, Effect()), sensing, protocol, seed)
        t1 = time.perf_counter()
        result = analyse_condition(Condition(info, tuple(r.run for r in runs)))
        t2 = time.perf_counter()
        for _, row in result.table.iterrows():
            regime, omega = truth(name, params, row.u_c, row.start, sensing, protocol)
            model = expected_by_model(row.u_c, points[name])
            vib = regime in ("stick_slip", "cycle")
            if (model == "equilibrium" and regime != "equilibrium") or (
                    model == "vibrating" and not vib):
                print(f"  WARNING: truth {regime!r} at {row.u_c} V ({row.start}) contradicts the "
                      f"model's stability ({model})")
            extrapolated = bool(row.get("extrapolated", False))
            # The decay rate of an extrapolated equilibrium against -Re lambda of the true
            # model's linearisation at the true equilibrium, in its standard errors.
            rate_z = np.nan
            if extrapolated and row.regime == regime == "equilibrium" and omega > 0:
                linear = -float(np.max(np.linalg.eigvals(jacobian(params, omega)).real))
                rate_z = (row.decay_rate - linear) / row.decay_rate_se
            rows.append({
                "variant": label, "set": name, "run": row.run, "u_c": row.u_c,
                "start": row.start, "truth": regime, "regime": row.regime,
                "settled": bool(row.settled), "extrapolated": extrapolated,
                "wrong": bool(row.settled) and regime != "" and row.regime != regime,
                "omega_err_dw": (row.omega_mean - omega) / row.omega_resolution
                if row.regime == regime == "equilibrium" else np.nan,
                "rate_err_se": rate_z,
                "reason": row.settle_reason,
                "record_s": t1 - t0, "analyse_s": t2 - t1,
            })
        print(f"  {label} / {name}: {len(result.table)} runs, recorded in {t1 - t0:.1f} s, "
              f"analysed in {t2 - t1:.1f} s", flush=True)
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one friction set, 8 voltages")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    started = time.perf_counter()
    sets = {k: v for k, v in FRICTION_SETS.items() if not args.quick or k in QUICK_SETS}
    points = {name: model_points(p) for name, p in sets.items()}
    for name, (b, c, e) in points.items():
        print(f"{name}: model B = u_h1 = {b:.4g} V, C = u_h2 = {c:.4g} V, fold E = {e:.4g} V")
    frames = []
    for label, (sensing, protocol) in VARIANTS.items():
        if args.quick:
            protocol = replace(protocol, steady_u_c=QUICK_GRID)
        frames.append(run_variant(label, sensing, protocol, sets, points, args.seed))
    df = pd.concat(frames, ignore_index=True)
    table = df.groupby("variant", sort=False).agg(
        runs=("run", "size"),
        not_settled_pct=("settled", lambda s: 100 * (1 - s.mean())),
        extrapolated_pct=("extrapolated", lambda s: 100 * s.mean()),
        misclassified=("wrong", "sum"),
        transient_as_cycle=("wrong", lambda w: int((w & (df.loc[w.index, "regime"] == "cycle"))
                                                   .sum())),
        max_omega_err_dw=("omega_err_dw", lambda e: np.nanmax(np.abs(e)) if e.notna().any()
                          else np.nan),
        rate_within_3se_pct=("rate_err_se", lambda z: 100 * np.mean(np.abs(z[z.notna()]) <= 3)
                             if z.notna().any() else np.nan),
        max_rate_err_se=("rate_err_se", lambda z: np.nanmax(np.abs(z)) if z.notna().any()
                         else np.nan),
        unknown_truth=("truth", lambda t: int((t == "").sum())),
    )
    pd.set_option("display.width", 160)
    pd.set_option("display.max_colwidth", 200)
    print()
    print(f"friction sets: {', '.join(sets)}; seed {args.seed}")
    print(table.to_string(float_format=lambda x: f"{x:.3g}"))
    off = df[df.rate_err_se.abs() > 3]
    if len(off):
        print("\nextrapolated equilibria whose decay rate is more than 3 standard errors from -Re "
              "lambda of the true model:")
        for r in off.itertuples():
            print(f"  {r.variant[:14]:14s} {r.set:7s} {r.u_c:4g} V {r.start:8s} "
                  f"{r.rate_err_se:+.1f} SE: {r.reason[:150]}")
    wrong = df[df.wrong]
    if len(wrong):
        print("\nmisclassified runs:")
        print(wrong[["variant", "set", "run", "u_c", "start", "truth", "regime", "reason"]]
              .to_string(index=False))
    lost = df[~df.settled]
    if len(lost):
        print("\nnot settled (first 160 characters of the reason):")
        for r in lost.itertuples():
            print(f"  {r.variant[:14]:14s} {r.set:7s} {r.u_c:4g} V {r.start:8s} truth "
                  f"{r.truth:12s} {r.reason[:160]}")
    print(f"\ntotal time {time.perf_counter() - started:.0f} s (recording "
          f"{df.groupby(['variant', 'set']).record_s.first().sum():.0f} s, analysis "
          f"{df.groupby(['variant', 'set']).analyse_s.first().sum():.0f} s)")


if __name__ == "__main__":
    main()
