"""[discrepancy] benchmark: confusion matrix and detection rate against strength.

Virtual-set-up datasets (the tests' small protocol, 20 runs each) with one effect of
``stickslip.rig.EFFECTS`` at three strengths (low, shipped-like, high) and several seeds, plus
datasets without an effect and with an effect outside the candidates (motor_lag). Prints the
confusion matrix (true effect x verdict), the detection rate per strength and the time per
diagnosis. Run: ``.venv/bin/python benchmarks/bench_discrepancy.py [--seeds N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_discrepancy import condition_with  # noqa: E402

from stickslip import discrepancy as D  # noqa: E402
from stickslip.model import NOMINAL  # noqa: E402

#: (low, shipped-like, high) strengths per effect, units of stickslip.rig.EFFECTS.
STRENGTHS = {
    "position_friction": (0.03, 0.08, 0.15),
    "frictional_memory": (0.05, 0.15, 0.3),
    "dwell_stiction": (0.1, 0.25, 0.4),
    "thermal_drift": (0.01, 0.025, 0.04),
    "string_damping": (0.001, 0.004, 0.008),
    "motor_lag": (0.05, 0.1, 0.2),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=2, help="seeds per effect and strength")
    args = ap.parse_args()
    cases = [(e, s, seed) for e, ss in STRENGTHS.items() for s in ss
             for seed in range(args.seeds)]
    cases += [("none", 0.0, seed) for seed in range(3 * args.seeds)]
    confusion: Counter = Counter()
    by_strength: dict[tuple[str, int], list[bool]] = {}
    times = []
    for effect, strength, seed in cases:
        obs = D.observations(condition_with(effect, strength, 1000 + seed), NOMINAL.k_m)
        t0 = time.perf_counter()
        verdict = D.diagnose(obs, {"omega_sl": 1.0, "delta_sl": 1.5}).verdict
        times.append(time.perf_counter() - t0)
        label = "+".join(verdict)
        confusion[(effect, label)] += 1
        if effect in STRENGTHS:
            level = STRENGTHS[effect].index(strength)
            ok = (verdict == [effect]) if effect in D.CANDIDATES else not (
                set(verdict) & set(D.CANDIDATES))
            by_strength.setdefault((effect, level), []).append(ok)
        print(f"{effect:18s} {strength:8.4g} seed {seed}: {label}  ({times[-1]:.1f} s)",
              flush=True)
    labels = sorted({v for _, v in confusion})
    truths = list(STRENGTHS) + ["none"]
    print(f"\n{len(cases)} datasets; diagnosis {sum(times) / len(times):.1f} s each (mean)")
    print("\nconfusion matrix (rows: hidden effect, columns: verdict)")
    print(f"{'':18s}" + "".join(f"{v[:14]:>15s}" for v in labels))
    for t in truths:
        print(f"{t:18s}" + "".join(f"{confusion[(t, v)]:15d}" for v in labels))
    print("\ndetection rate (named alone; motor_lag: no candidate named) per strength")
    for e, ss in STRENGTHS.items():
        cells = [f"{s:g}: {sum(by_strength[(e, k)])}/{len(by_strength[(e, k)])}"
                 for k, s in enumerate(ss)]
        print(f"{e:18s} " + "   ".join(cells))
    n_none = sum(confusion[("none", v)] for v in labels)
    print(f"none correct: {confusion[('none', 'none')]}/{n_none}")
    wrong = sum(n for (t, v), n in confusion.items()
                if any(x in D.CANDIDATES and x != t for x in v.split("+")))
    print(f"wrong names: {wrong}")


if __name__ == "__main__":
    main()
