"""Every branch of periodic orbits of one parameter set, and their turning points in ``u_c``.

A branch is started at each Hopf point and at the stick-slip cycles reached by simulations from
rest at the ``seeds`` voltages, unless they lie on a branch already found
(:mod:`stickslip.continuation.starts`), and followed
(:func:`~stickslip.continuation.following.follow`). Where it ends at a grazing orbit the other
family is started there, into its own side, and followed on: a *path* is the list of segments
so joined (:func:`periodic_branches`).

**D** and **E** of Fig. 9 are the lowest and the highest turning point in ``u_c`` of the paths
(:func:`turning_points`). In the nominal case they are *discontinuous fold bifurcations*: the
branch turns at the grazing orbit, where the Floquet multipliers jump across the unit circle
instead of passing through +1 (Leine et al., ref. [29] of the paper). A smooth fold is located
by cubic Hermite interpolation of ``u_c`` along the arclength between the two orbits whose
tangents bracket it (error ~ step^4).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..results import ORBIT_SLIP, ORBIT_STICK_SLIP, ORBIT_WORDS
from .following import BranchPoint, Segment, follow, hopf_end, stick_slip_point
from .maps import FloatArray, Shooting
from .starts import from_hopf, from_seed, slip_from_grazing, stick_slip_from_grazing

log = logging.getLogger(__name__)

#: Ends of a segment that the notes of ``points.json`` report (the others are bifurcations or
#: the range).
_REPORTED_ENDS = ("failed", "max_points", "stalled")


@dataclass(slots=True)
class _BranchSearch:
    """The paths found so far, the notes on what could not be done, the grazing orbits
    reached (their ``(w, u)``) and the Hopf points a branch started or ended at."""

    shooting: Shooting
    hopfs: list[tuple[float, float, float]]
    paths: list[list[Segment]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    grazings: list[FloatArray] = field(default_factory=list)
    reached_hopf: set[int] = field(default_factory=set)

    def nearest_hopf(self, u: float) -> int | None:
        return int(np.argmin([abs(h[0] - u) for h in self.hopfs])) if self.hopfs else None

    def known(self, g: BranchPoint) -> bool:
        """Whether the grazing orbit ``g`` was reached before."""
        key = np.array([g.y[0], g.y[-1]])
        scale = max(1.0, abs(key[0]))
        return any(np.linalg.norm(key - k) < 1e-5 * scale for k in self.grazings)

    def across_grazings(self, path: list[Segment]) -> None:
        """Switch families at every grazing end of ``path`` and follow on, until another end;
        a slip branch that ends at a Hopf point gets the Hopf point as its last point."""
        sh = self.shooting
        while path[-1].end == "grazing":
            g = path[-1].points[-1]
            if self.known(g):
                path[-1].end = "grazing (known)"
                return
            self.grazings.append(np.array([g.y[0], g.y[-1]]))
            if path[-1].kind == ORBIT_SLIP:
                first = stick_slip_from_grazing(sh, g)
                system = sh.stick
            else:
                first = slip_from_grazing(g)
                system = sh.slip
            if first is None:
                self.notes.append(f"no {ORBIT_WORDS[system.kind]} branch could be started at "
                                  f"the grazing orbit at u_c = {g.y[-1]:.6f} V")
                return
            log.info("  grazing at u_c = %.6f V: following the %s branch", g.y[-1],
                     ORBIT_WORDS[system.kind])
            path.append(follow(sh, system, first, "grazing", 1e-3))
        if path[-1].end == "hopf" and (k := self.nearest_hopf(path[-1].points[-1].y[-1])
                                       ) is not None:
            last = path[-1].points[-1]
            u_h, omega_h, _ = self.hopfs[k]
            path[-1].points.append(hopf_end(u_h, omega_h, sh.maps.steady(omega_h), last))
            path[-1].hopf_u = u_h
            self.reached_hopf.add(k)

    def from_hopf_points(self) -> None:
        """A path from every Hopf point in the range that no path has reached yet."""
        sh, s = self.shooting, self.shooting.settings
        for k, (u_h, omega_h, _) in enumerate(self.hopfs):
            if k in self.reached_hopf or not s.u_min <= u_h <= s.u_max:
                continue
            log.info("branch from the Hopf point at u_c = %.6f V", u_h)
            first = from_hopf(sh, u_h, omega_h)
            if first is None:
                self.notes.append(f"no periodic orbit could be started at the Hopf point u_c "
                                  f"= {u_h:.6f} V")
                continue
            self.reached_hopf.add(k)
            seg = follow(sh, sh.slip, [first], "hopf", 0.5 * s.hopf_amplitude * omega_h)
            seg.hopf_u = u_h
            path = [seg]
            self.across_grazings(path)
            self.paths.append(path)

    def from_seeds(self) -> None:
        """A path from the stick-slip cycle of every seed that lies on no path yet, followed
        both ways."""
        sh, s = self.shooting, self.shooting.settings
        for u in s.seeds:
            if not s.u_min <= u <= s.u_max:
                continue
            pt = from_seed(sh, u)
            if pt is None:
                self.notes.append(f"the simulation from rest at the seed u_c = {u} V ends on "
                                  "no stick-slip cycle")
                continue
            if _on_known_branch(self.paths, pt):
                log.info("seed at u_c = %.4f V lies on a branch already found", u)
                continue
            log.info("branch from the simulated stick-slip cycle at u_c = %.4f V", u)
            back_first = BranchPoint(y=pt.y, ret=pt.ret, J=pt.J, tangent=-pt.tangent,
                                     multipliers=pt.multipliers)
            back = follow(sh, sh.stick, [back_first], "seed", 1e-3)
            fwd = follow(sh, sh.stick, [pt], "seed", 1e-3)
            for pnt in back.points:  # one orientation along the merged segment
                pnt.tangent = -pnt.tangent
            merged = Segment(kind=ORBIT_STICK_SLIP, points=back.points[::-1] + fwd.points[1:],
                             start=f"seed at {u:g} V, followed back to: {back.end}",
                             end=fwd.end, start_reason=back.end)
            path = [merged]
            self.across_grazings(path)
            if back.end == "grazing":  # follow on from the other end too, and join the two
                other = [_reversed(merged)]
                other[0].end = "grazing"
                self.across_grazings(other)
                path = [_reversed(seg) for seg in reversed(other[1:])] + path
            self.paths.append(path)


def _notes_on_ends(paths: list[list[Segment]], max_multiplier: float) -> list[str]:
    """What the notes of ``points.json`` say about the ends of the segments that are no
    bifurcation: where single shooting gave up, and branches that failed or stalled."""
    notes = []
    for path in paths:
        for seg in path:
            last = seg.points[-1]
            word = ORBIT_WORDS[seg.kind]
            if seg.end == "multiplier above max_multiplier":
                notes.append(f"a {word} branch was not followed beyond u_c = "
                             f"{last.y[-1]:.4f} V, where its Floquet multiplier exceeds "
                             f"max_multiplier = {max_multiplier:g} (single shooting)")
            elif seg.end in _REPORTED_ENDS:
                notes.append(f"a {word} branch ends at u_c = {last.y[-1]:.4f} V ({seg.end})")
            if seg.start_reason in _REPORTED_ENDS:
                notes.append(f"a {word} branch ends at u_c = {seg.points[0].y[-1]:.4f} V "
                             f"({seg.start_reason})")
    return notes


def periodic_branches(shooting: Shooting, hopfs: list[tuple[float, float, float]]
                      ) -> tuple[list[list[Segment]], list[str]]:
    """Paths of periodic branches (each a list of segments joined at grazing orbits), from the
    Hopf points ``hopfs`` (``(u_c, omega_eq, frequency)``,
    :func:`stickslip.continuation.diagram.hopf_points`) and the seeds; and notes on what could
    not be done."""
    search = _BranchSearch(shooting, hopfs)
    search.from_hopf_points()
    search.from_seeds()
    return search.paths, search.notes + _notes_on_ends(search.paths,
                                                       shooting.settings.max_multiplier)


def _reversed(seg: Segment) -> Segment:
    """``seg`` followed the other way."""
    points = [BranchPoint(y=p.y, ret=p.ret, J=p.J, tangent=-p.tangent,
                          multipliers=p.multipliers, grazing=p.grazing, hopf=p.hopf,
                          twin=p.twin) for p in reversed(seg.points)]
    return Segment(kind=seg.kind, points=points, start=seg.end,
                   end=seg.start_reason or seg.start, name=seg.name, hopf_u=seg.hopf_u)


def _on_known_branch(paths: list[list[Segment]], pt: BranchPoint) -> bool:
    """Whether the stick-slip orbit ``pt`` lies on a stick-slip segment of ``paths``."""
    w, u = pt.y[0], pt.y[-1]
    for path in paths:
        for seg in path:
            if seg.kind != ORBIT_STICK_SLIP:
                continue
            for a, b in zip(seg.points[:-1], seg.points[1:], strict=False):
                ua, ub = a.y[-1], b.y[-1]
                if min(ua, ub) <= u <= max(ua, ub) and ua != ub:
                    wi = a.y[0] + (b.y[0] - a.y[0]) * (u - ua) / (ub - ua)
                    if abs(wi - w) < 1e-3 * max(1.0, abs(w)):
                        return True
    return False


# ---------------------------------------------------------------------------------------------
# Turning points
# ---------------------------------------------------------------------------------------------
def _hermite_extremum(s0: float, s1: float, u0: float, u1: float, d0: float, d1: float
                      ) -> tuple[float, float]:
    """Extremum of the cubic Hermite interpolant of u(s) on [s0, s1]: (s*, u*)."""
    h = s1 - s0
    # u(x) = a + b x + c x^2 + d x^3 with x in [0, 1]
    a, b = u0, d0 * h
    c = 3 * (u1 - u0) - (2 * d0 + d1) * h
    d = 2 * (u0 - u1) + (d0 + d1) * h
    roots = np.roots([3 * d, 2 * c, b]) if abs(d) > 1e-300 else np.roots([2 * c, b])
    roots = [float(x.real) for x in np.atleast_1d(roots) if abs(x.imag) < 1e-12 and
             -1e-9 <= x.real <= 1 + 1e-9]
    x = roots[0] if roots else (0.0 if abs(d0) < abs(d1) else 1.0)
    return s0 + x * h, a + b * x + c * x**2 + d * x**3


def _common_unknowns(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two orbits' unknowns in the same space: across a grazing junction a slip orbit's
    ``(w, m, z, u)`` loses ``m`` beside a stick-slip orbit's ``(w, z, u)``."""
    if a.size > b.size:
        return stick_slip_point(a), b
    if b.size > a.size:
        return a, stick_slip_point(b)
    return a, b


def turning_points(paths: list[list[Segment]]) -> list[dict[str, Any]]:
    """Turning points in u_c along each path: at a grazing corner (discontinuous fold) or
    inside a segment (smooth fold, refined by Hermite interpolation).

    Each is ``{u_c [V], omega_max, omega_min [rad/s], period [s], kind ("max" or "min" of
    u_c), type ("discontinuous fold" or "fold"), grazing, virtual, segments (before, after),
    point}``; ``virtual``: a smooth fold of slip orbits that reach ``omega_l <= 0`` (the lower
    disc held in slip through 0, as the return map extends the slip family: not an orbit of
    the system, where the disc would stick).
    """
    folds = []
    for path in paths:
        seq: list[tuple[Segment, int]] = []
        for seg in path:
            start = 1 if seq and seg.points[0].grazing else 0
            seq += [(seg, i) for i in range(start, len(seg.points))]
        for k in range(1, len(seq) - 1):
            (sa, ia), (sb, ib), (sc, ic) = seq[k - 1], seq[k], seq[k + 1]
            ua, ub, uc = sa.points[ia].y[-1], sb.points[ib].y[-1], sc.points[ic].y[-1]
            if (ub - ua) * (uc - ub) >= 0:
                continue
            pb = sb.points[ib]
            kind = "max" if ub > ua else "min"
            if pb.grazing and (sb is not sc or sa is not sb):
                # The corner: the orbit that grazes is the turning point.
                before = sa if sa is not sb else sb
                after = sc if sc is not sb else sb
                folds.append({"u_c": ub, "omega_max": pb.ret.omega_l[1], "omega_min": 0.0,
                              "period": pb.ret.period, "kind": kind,
                              "type": "discontinuous fold", "grazing": True, "virtual": False,
                              "segments": (before, after), "point": pb})
                continue
            # Smooth fold between seq[k-1] and seq[k+1]: where t_U (u_c, the last unknown)
            # changes sign.
            pts = [sa.points[ia], pb, sc.points[ic]]
            j = 0 if pts[0].tangent[-1] * pts[1].tangent[-1] <= 0 else 1
            p0, p1 = pts[j], pts[j + 1]
            y0, y1 = _common_unknowns(p0.y, p1.y)
            ds = float(np.linalg.norm(y1 - y0))
            s_star, u_star = _hermite_extremum(0.0, ds, y0[-1], y1[-1], p0.tangent[-1],
                                               p1.tangent[-1])
            f = s_star / ds if ds else 0.0
            omega_min = p0.ret.omega_l[0] + f * (p1.ret.omega_l[0] - p0.ret.omega_l[0])
            folds.append({"u_c": u_star,
                          "omega_max": p0.ret.omega_l[1] + f * (p1.ret.omega_l[1]
                                                                - p0.ret.omega_l[1]),
                          "omega_min": max(omega_min, 0.0),
                          "period": p0.ret.period + f * (p1.ret.period - p0.ret.period),
                          "kind": kind, "type": "fold", "grazing": False,
                          "virtual": sb.kind == ORBIT_SLIP and omega_min <= 0.0,
                          "segments": (sb, sb), "point": pb})
    return folds
