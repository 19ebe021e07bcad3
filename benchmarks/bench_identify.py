"""Accuracy of the identification on virtual-set-up data without hidden effects.

For several friction sets and seeds, records a condition on the rig (default sensing: 2000
counts/rev, 200 Hz, 5 mV amplifier noise) with the protocol below, identifies it, and prints per
parameter the error against the truth and whether the 95 % interval covers it, and per dataset
why stage 2 stopped (in how many it converged). Targets of issue
[identification]: every parameter within 2 % (omega_sl, delta_sl, T_cl within 5 %), intervals
covering the truth in at least 90 % of cases.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/bench_identify.py [--seeds N]``).
"""

import argparse
import time

import numpy as np
import pandas as pd

from stickslip.identify import FIT_NAMES, IdentificationSettings, identify
from stickslip.logs import Condition, ConditionInfo
from stickslip.model import NOMINAL
from stickslip.rig import ConditionSpec, Effect, Protocol, Sensing, record_condition

FRICTION_SETS = {
    "table1": NOMINAL,
    "low_force": NOMINAL.replace(T_sl=0.17, T_cl=0.04, omega_sl=0.85, delta_sl=1.9, b_l=0.0165),
}
PROTOCOL = Protocol(staircase_dwell_s=10.0, constant_u=(0.6, 1.5), constant_duration_s=30.0,
                    steady_u_c=(0.3, 0.9, 1.5, 2.1, 2.7, 3.4, 4.3), steady_duration_s=40.0)
TARGET = {name: 0.05 if name in ("omega_sl", "delta_sl", "T_cl") else 0.02 for name in FIT_NAMES}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    rows, stops = [], []
    for set_name, truth in FRICTION_SETS.items():
        for seed in range(1, args.seeds + 1):
            info = ConditionInfo(id=f"{set_name}_{seed}", normal_force_N=20.5,
                                 temperature_C=(25.0, 30.0), lubricant="ondina oil 68",
                                 known={"k_m": truth.k_m})
            runs = record_condition(ConditionSpec(info, truth, Effect()), Sensing(), PROTOCOL,
                                    seed)
            start = time.perf_counter()
            result = identify([Condition(info, tuple(r.run for r in runs))],
                              IdentificationSettings(bootstrap=400, seed=seed))
            elapsed = time.perf_counter() - start
            stats = result.to_dict(0)["statistics"]
            stops.append(stats["converged"])
            doc = result.to_dict(0)["parameters"]
            for name in FIT_NAMES:
                true = getattr(truth, name)
                value, se = doc[name]["value"], doc[name]["standard_error"]
                rows.append({"set": set_name, "seed": seed, "parameter": name, "true": true,
                             "value": value, "rel_error": (value - true) / abs(true),
                             "abs_error": value - true, "se": se,
                             "covered": abs(value - true) <= 1.96 * se, "seconds": elapsed})
            print(f"{set_name} seed {seed}: identified in {elapsed:.1f} s, stage 2 "
                  f"{stats['stopping']} after {stats['iterations']} iterations (Gauss-Newton "
                  f"step {stats['gauss_newton_step_standard_errors']:.2g} standard errors)",
                  flush=True)
    df = pd.DataFrame(rows)
    table = df.groupby("parameter", sort=False).agg(
        mean_abs_rel_error_pct=("rel_error", lambda e: 100 * np.mean(np.abs(e))),
        max_abs_rel_error_pct=("rel_error", lambda e: 100 * np.max(np.abs(e))),
        max_abs_error=("abs_error", lambda e: np.max(np.abs(e))),
        coverage_pct=("covered", lambda c: 100 * np.mean(c)),
    )
    table["target_pct"] = [100 * TARGET[n] for n in table.index]
    table["within_target"] = table.max_abs_rel_error_pct <= table.target_pct
    pd.set_option("display.width", 140)
    print()
    print(f"{len(FRICTION_SETS)} friction sets x {args.seeds} seeds; "
          f"mean identification time {df.seconds.mean():.1f} s")
    print(table.to_string(float_format=lambda x: f"{x:.3g}"))
    print(f"\nstage 2 converged in {sum(stops)} of {len(stops)} datasets")
    print(f"overall coverage of the 95 % intervals: {100 * df.covered.mean():.1f} % "
          f"({df.covered.sum()} of {len(df)})")


if __name__ == "__main__":
    main()
