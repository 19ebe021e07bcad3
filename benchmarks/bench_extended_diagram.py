"""Fold E of laws with friction states by path following, checked against simulation, and the
quasi-static sweeps it replaces in the diagnosis (issue [diagnosis], item 5).

For each parameter set and lower law with internal states (a friction memory as a time lag
or a LuGre-type state, dwell-time stiction, both), the diagram is followed with the states
among the unknowns of the return maps (``stickslip.continuation.bifurcation_diagram``, default
settings). E is then checked by simulation: from the followed stable stick-slip orbit nearest
below E (its section point with its states, ``section_state``), 300 s at ``E - delta`` must
still stick-slip at the end and 300 s at ``E + delta`` must not, for ``delta`` = 1e-3 V (the
issue's accuracy) and 1e-4 V.
The sweep and bisection the diagnosis used before (``stickslip.discrepancy.sweep_diagram``,
step 0.1 V, six bisections) is timed beside it, with its E's distance to the followed one.

Run: ``.venv/bin/python benchmarks/bench_extended_diagram.py`` (``--json FILE`` for the rows).
"""

import argparse
import json
import time

import numpy as np

from stickslip.continuation import bifurcation_diagram, section_state
from stickslip.continuation.following import solve_at_fixed
from stickslip.continuation.maps import Shooting
from stickslip.discrepancy import SimulationModel, sweep_diagram
from stickslip.model import NOMINAL, ExtendedStribeck
from stickslip.results import ORBIT_STICK_SLIP
from stickslip.simulate import simulate, warm_up

#: Table 1, and a lower normal force (static and Coulomb friction 0.6 times Table 1's).
SETS = {"table1": NOMINAL,
        "low_force": NOMINAL.replace(T_sl=0.6 * NOMINAL.T_sl, T_cl=0.6 * NOMINAL.T_cl,
                                     name="low_force")}
LAWS = {"memory 0.05 s": {"memory_tau": 0.05}, "memory 0.15 s": {"memory_tau": 0.15},
        "memory 0.4 s": {"memory_tau": 0.4},
        "dwell 5 %": {"dwell_gain": 0.05, "dwell_tau": 1.0},
        "dwell 15 %": {"dwell_gain": 0.15, "dwell_tau": 1.0},
        "memory 0.15 s + dwell 10 %": {"memory_tau": 0.15, "dwell_gain": 0.10,
                                       "dwell_tau": 1.0},
        # LuGre-type memory: E where the stick-slip family ends (its break-aways reset it)
        "LuGre-type 0.05 rad": {"memory_slip": 0.05}, "LuGre-type 0.2 rad": {"memory_slip": 0.2},
        "LuGre-type 0.2 rad + dwell 10 %": {"memory_slip": 0.2, "dwell_gain": 0.10,
                                            "dwell_tau": 1.0}}


def vibrates_at(params, u: float, start) -> bool:
    """Whether a 300 s run at ``u`` from ``start`` still breaks away in its last 10 s."""
    res = simulate(params, u, np.array([0.0, 300.0]), initial=start)
    sw = res.switches
    t = sw.t[(sw.disc == "lower") & (sw.from_mode == 0)].to_numpy()
    return bool(t.size and t[-1] > 290.0)


def check(diagram, delta: float) -> bool:
    """Stick-slip on at ``E - delta``, off at ``E + delta``, both from the stick-slip orbit at
    ``E - delta`` (corrected by Newton at that voltage from the followed orbit nearest below)."""
    E = diagram.points["E"]["u_c"]
    t = diagram.table
    states = [c for c in t.columns if c.startswith("section_")
              and c not in ("section_omega_u", "section_omega_l")]
    below = t[(t.orbit == ORBIT_STICK_SLIP) & t.stable & (t.stick_fraction > 0)
              & (t.u_c < E - delta)]
    row = below.loc[below.u_c.idxmax()]
    stick = Shooting.of(diagram.params, diagram.settings).stick
    y = np.array([row.section_omega_u, *(row[c] for c in states), E - delta])
    orbit = solve_at_fixed(stick, y, 0.2 * row.period, stick.U, None)
    if orbit is not None:
        y = orbit.y
    start = section_state(diagram.params, y[0], 0.0, y[1:-1])
    return (vibrates_at(diagram.params, E - delta, start)
            and not vibrates_at(diagram.params, E + delta, start))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write the rows to this file")
    ap.add_argument("--no-sweeps", action="store_true", help="skip the old sweeps")
    ap.add_argument("--laws", default="", help="only the laws whose name contains this")
    args = ap.parse_args()
    warm_up()
    rows = []
    print(f"{'set':10s} {'law':28s} {'E [V]':>9s} {'type':19s} {'1e-3':>5s} {'1e-4':>5s} "
          f"{'follow [s]':>10s} {'sweep E':>9s} {'sweep-E':>8s} {'sweep [s]':>9s}")
    for set_name, base in SETS.items():
        for law_name, fields in LAWS.items():
            if args.laws not in law_name:
                continue
            law = ExtendedStribeck.from_law(base.lower_friction, **fields)
            params = base.with_lower_friction(law).replace(name=f"{set_name}: {law_name}")
            t0 = time.perf_counter()
            d = bifurcation_diagram(params)
            t_follow = time.perf_counter() - t0
            E = d.points["E"]["u_c"]
            row = {"set": set_name, "law": law_name, "E": E, "type": d.points["E"]["type"],
                   "follow_s": t_follow, "map_evaluations": d.points["statistics"][
                       "map_evaluations"]}
            if E is not None:
                row["check_1e-3"], row["check_1e-4"] = check(d, 1e-3), check(d, 1e-4)
            if not args.no_sweeps:
                t0 = time.perf_counter()
                _, meta = sweep_diagram(SimulationModel(base, law), 6.0, 0.1)
                row["sweep_s"] = time.perf_counter() - t0
                row["sweep_E"] = meta["E"]["u_c"]
            rows.append(row)
            nan = float("nan")
            E_f = nan if E is None else E
            sweep_E = nan if row.get("sweep_E") is None else row["sweep_E"]
            print(f"{set_name:10s} {law_name:28s} {E_f:9.5f} {row['type'] or '':19s} "
                  f"{str(row.get('check_1e-3', '-')):>5s} {str(row.get('check_1e-4', '-')):>5s} "
                  f"{t_follow:10.1f} {sweep_E:9.5f} {sweep_E - E_f:8.4f} "
                  f"{row.get('sweep_s', nan):9.1f}", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
