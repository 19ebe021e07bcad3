"""[discrepancy] benchmark: confusion matrix and detection rate against strength.

Virtual-set-up datasets of about 20 runs in two protocols, with one effect of
``stickslip.rig.EFFECTS`` at three strengths and several seeds, plus datasets without an effect
and with an effect outside the candidates (motor_lag):

``A``  the tests' protocol: staircases up and down in both directions, 30 s records, the
       shipped encoders (2000 counts/rev, 200 Hz), ``started_at`` logged;
``B``  one direction only (no negative staircase), 60 s steady and constant records, other
       encoders and sampling (1024 counts/rev, 250 Hz), no ``started_at``;
``C``  (only with ``--protocols C``) A with incremental encoders reset at each run's start
       while the discs keep their angle: position friction's phase differs between runs, and
       the logs do not say so (no ``angle_zero``: the diagnosis tries both forms);
``D``  (only with ``--protocols D``) B with the encoders reset as in C.

Frictional memory is hidden in both forms of its law, a time lag (``frictional_memory``) and a
LuGre-type state fading over a slip angle (``frictional_memory_slip``); the form the diagnosis
chose is printed per label.

The strengths per effect (:data:`STRENGTHS`) are half the lowest the tests hide
(``tests/test_discrepancy.RANGES``), that lowest, and a middle one. Prints the confusion matrix
(true effect x verdict), the detection rate per strength and protocol, the rate of ``none``
right, the wrong names and the time per diagnosis. Run:
``.venv/bin/python benchmarks/bench_discrepancy.py [--seeds N] [--jobs N] [--json F]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_discrepancy import FORMS as TEST_FORMS  # noqa: E402
from test_discrepancy import HELD_ONE_DIRECTION, INFO, RANGES, SMALL  # noqa: E402

from stickslip import discrepancy as D  # noqa: E402
from stickslip import rig  # noqa: E402
from stickslip.effects import REGISTRY  # noqa: E402
from stickslip.logs import Condition  # noqa: E402
from stickslip.model import NOMINAL  # noqa: E402

#: (half the tests' lowest, the tests' lowest, middle) per effect, units of
#: stickslip.rig.EFFECTS; quadratic_drag (a friction curve outside eq. 4's form, no missing
#: cause: right is no name and not "unexplained") at drags of 2, 5 and 10 % of T_sl at 5 rad/s.
STRENGTHS = {**{e: (lo / 2, lo, 0.5 * (lo + hi)) for e, (lo, hi) in RANGES.items()},
             "quadratic_drag": tuple(f * NOMINAL.T_sl / 25.0 for f in (0.02, 0.05, 0.1))}
#: Datasets of an effect in another form: label -> (effect, further law fields, form of its
#: law); a ripple twice per revolution, and a LuGre-type memory (``frictional_memory_slip``,
#: from the tests' ``FORMS``: a slip angle [rad]).
FORMS = {"position_friction_2h": ("position_friction", (("ripple_order", 2.0),), ""),
         **{label: (name, (), form) for label, (name, form) in TEST_FORMS.items()}}
STRENGTHS["position_friction_2h"] = STRENGTHS["position_friction"]
#: Friction curves of the datasets without an effect: the virtual set-up's, one without a
#: Stribeck drop (T_sl = T_cl: no negative damping) and a nearly flat one (a drop of 10 % of
#: T_cl, as at low normal force).
FRICTION = {"nominal": NOMINAL, "flat": NOMINAL.replace(T_sl=NOMINAL.T_cl),
            "nearly_flat": NOMINAL.replace(T_sl=1.1 * NOMINAL.T_cl)}
#: What is right for an effect that is not a candidate: no candidate named, and for a friction
#: curve's shape also not "unexplained".
NOT_UNEXPLAINED = ("none", "quadratic_drag")

PROTOCOLS: dict[str, tuple[rig.Protocol, rig.Sensing]] = {
    "A": (SMALL, rig.Sensing()),
    "B": (dataclasses.replace(SMALL, negative_staircase=False, constant_u=(0.8, 2.0, 3.0),
                              constant_duration_s=60.0, steady_duration_s=60.0),
          rig.Sensing(counts_per_rev_upper=1024, counts_per_rev_lower=1024,
                      sample_rate_Hz=250.0, log_started_at=False)),
    # A's and B's runs with incremental encoders reset at each run's start (the physical angle
    # carries over): a phase per run (not in the default set).
    "C": (SMALL, rig.Sensing(zero_per_run=True)),
}
PROTOCOLS["D"] = (PROTOCOLS["B"][0], dataclasses.replace(PROTOCOLS["B"][1], zero_per_run=True))


def _one(case: tuple[str, float, int, str, str]) -> dict:
    effect, strength, seed, proto, friction = case
    protocol, sensing = PROTOCOLS[proto]
    name, law, form = FORMS.get(effect, (effect, (), ""))
    spec = rig.ConditionSpec(INFO, FRICTION[friction], rig.Effect(name, strength, law=law,
                                                                  form=form))
    runs = rig.record_condition(spec, sensing, protocol, 1000 + seed)
    cond = Condition(INFO, tuple(r.run for r in runs))
    obs = D.observations(cond, NOMINAL.k_m)
    t0 = time.perf_counter()
    # The shape start is deliberately off, as in the tests; runs in one direction leave the
    # upper disc's asymmetry to be held, as the identification would mark it.
    held = HELD_ONE_DIRECTION if not protocol.negative_staircase else None
    d = D.diagnose(obs, {"omega_sl": 1.0, "delta_sl": 1.5}, held=held)
    return {"effect": effect if friction == "nominal" else f"none_{friction}",
            "strength": strength, "seed": seed, "protocol": proto, "friction": friction,
            "runs": len(runs), "verdict": d.verdict,
            "curve_refined": getattr(d, "curve_refined", False),
            "seconds": time.perf_counter() - t0,
            "forms": {t.candidate: t.form for t in d.tests if t.significant and t.form},
            "tests": [(t.candidate, t.base, round(t.gain, 4), t.p_value) for t in d.tests]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3, help="seeds per effect, strength, protocol")
    ap.add_argument("--jobs", type=int, default=2, help="processes")
    ap.add_argument("--protocols", default="AB")
    ap.add_argument("--effects", default=",".join(list(STRENGTHS) + ["none"]))
    ap.add_argument("--frictions", default=",".join(FRICTION),
                    help="friction curves of the datasets without an effect")
    ap.add_argument("--json", help="write every case's verdict and tests here")
    args = ap.parse_args()
    # One BLAS thread per worker, as Snakemake gives the pipeline's jobs: with the default
    # every process spawns one per core, and two workers oversubscribe the cores (their
    # diagnoses took 28 s each instead of about 5 s). The spawned workers inherit it.
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    chosen = args.effects.split(",")
    cases = [(e, s, seed, p, "nominal") for p in args.protocols for e, ss in STRENGTHS.items()
             if e in chosen for s in ss for seed in range(args.seeds)]
    if "none" in chosen:
        cases += [("none", 0.0, seed, p, f) for p in args.protocols
                  for f in args.frictions.split(",")
                  for seed in range(3 * args.seeds if f == "nominal" else args.seeds)]
    t_all = time.perf_counter()
    results = []
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for r in pool.imap_unordered(_one, cases):
            results.append(r)
            print(f"{r['protocol']} {r['effect']:18s} {r['strength']:8.4g} seed {r['seed']}: "
                  f"{'+'.join(r['verdict'])}{' (curve refined)' if r['curve_refined'] else ''}"
                  f"  ({r['seconds']:.1f} s)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    confusion: Counter = Counter((r["effect"], "+".join(r["verdict"])) for r in results)
    labels = sorted({v for _, v in confusion})
    truths = [e for e in list(STRENGTHS) + ["none"] + [f"none_{f}" for f in FRICTION
                                                       if f != "nominal"]
              if e in chosen or (e.startswith("none") and "none" in chosen)]
    times = [r["seconds"] for r in results]
    print(f"\n{len(results)} datasets (protocols {args.protocols}); diagnosis "
          f"{sum(times) / len(times):.1f} s each "
          f"(mean), {time.perf_counter() - t_all:.0f} s wall on {args.jobs} processes")
    print("\nconfusion matrix (rows: hidden effect, columns: verdict)")
    print(f"{'':18s}" + "".join(f"{v[:22]:>23s}" for v in labels))
    for t in truths:
        print(f"{t:18s}" + "".join(f"{confusion[(t, v)]:23d}" for v in labels))

    def truth(r: dict) -> str:
        return FORMS.get(r["effect"], (r["effect"],))[0]

    def right(r: dict) -> bool:
        if truth(r) in D.CANDIDATES:
            return r["verdict"] == [truth(r)]
        if r["effect"].startswith("none"):
            return r["verdict"] == ["none"]
        if r["effect"] in NOT_UNEXPLAINED:
            return r["verdict"] == ["none"]
        return not set(r["verdict"]) & set(D.CANDIDATES)  # outside the list: no wrong name

    print("\ndetection rate (named alone; motor_lag: no candidate named; quadratic_drag: "
          "'none'), per strength, protocols " + " / ".join(args.protocols))
    for e, ss in STRENGTHS.items():
        if e not in chosen:
            continue
        cells = []
        for s in ss:
            per = [sum(right(r) for r in results if r["effect"] == e and r["strength"] == s
                       and r["protocol"] == p) for p in args.protocols]
            n = sum(1 for r in results if r["effect"] == e and r["strength"] == s)
            cells.append(f"{s:<7.4g} {'/'.join(map(str, per))} of {n}")
        print(f"{e:18s} " + "   ".join(cells))
    for f in FRICTION:
        nones = [r for r in results if r["effect"].startswith("none")
                 and r.get("friction", "nominal") == f]
        if nones:
            print(f"none right ({f} friction curve): {sum(map(right, nones))}/{len(nones)}")
    print(f"curve refined: {sum(r.get('curve_refined', False) for r in results)} datasets, "
          + ", ".join(sorted({r['effect'] for r in results if r.get('curve_refined')})))
    wrong = sum(1 for r in results for x in r["verdict"]
                if x in D.CANDIDATES and x != truth(r))
    print(f"wrong names: {wrong}")
    # The form of a named cause's law (frictional memory: lag or LuGre-type slip).
    for e in chosen:
        name, _, form = FORMS.get(e, (e, (), ""))
        named = [r for r in results if r["effect"] == e and name in r["verdict"]]
        expected = form or next(iter(getattr(REGISTRY.get(name), "forms", ("",))))
        if named and expected:
            got = Counter(r["forms"].get(name, "") for r in named)
            print(f"form of {e}: {got[expected]}/{len(named)} named as {expected!r} "
                  f"({dict(got)})")


if __name__ == "__main__":
    main()
