"""Weighted variable-projection fits of the models to the observations, with constraints,
held parameters and cluster-robust covariances, and their cross-validation over runs."""

from __future__ import annotations

import functools
import itertools
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.linalg import lstsq as scipy_lstsq
from scipy.optimize import least_squares

from ..effects import candidates, run_of_name
from ..model import NOMINAL
from .candidates import (
    NONLINEAR_BOUNDS,
    NONLINEAR_STARTS,
    SHAPE,
    SHAPE_GRID,
    Model,
    ReferenceFriction,
    constraints,
    design,
    effects_of,
)
from .observations import Observations

log = logging.getLogger(__name__)
FloatArray = npt.NDArray[np.float64]


#: The paper's parameters that the diagnosis fits (``k_m`` is known and carries the scale).
PAPER_PARAMETERS: tuple[str, ...] = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u", "J_A",
                                     "T_sl", "T_cl", "omega_sl", "delta_sl", "b_l")
#: Coefficients of the upper disc's equation. The lower disc's and the break-away equations
#: are fitted divided by ``k_theta`` (:class:`Fitter`): every other coefficient is fitted as
#: its ratio to ``k_theta`` (times ``k_ref``), except those of the extensions that act in both
#: (``own_units`` of :class:`stickslip.effects.Effect`: ``c_theta``).
UPPER_COEFFICIENTS: tuple[str, ...] = ("J_u", "k_theta", "T_su", "dT_su", "b_u", "db_u")
_BOTH_EQUATIONS = tuple(n for e in candidates() for n in e.own_units)
#: Nuisance coefficients of the break-away equations, and their units.
NUISANCE_UNITS: dict[str, str] = {"T_static+": "N m", "T_static-": "N m", "nu": "N m s/rad"}
#: Which coefficient an undetermined direction of the design is removed by, first choice first
#: (among those that take part in it): the upper disc's asymmetries (symmetric friction is the
#: default), then the break-away nuisances (0); any other, the one with the largest share.
_HOLD_FIRST = ("dT_su", "db_u", "T_static-", "T_static+", "nu")
#: A direction of the column-scaled weighted design is undetermined when its singular value is
#: below this fraction of the largest (identical columns give ~1e-16; noise alone never comes
#: near: the smallest of data in both directions are ~1e-2).
SINGULAR_THRESHOLD = 1e-6
#: The Stribeck shape is undetermined when a direction of ``(log omega_sl, log delta_sl)`` has a
#: standard error above this (95 % interval wider than a factor e^(+-1)), or the fit runs to
#: the edge of its range: the case of a nil Stribeck drop, where the shape has nothing to
#: shape.
SHAPE_SE_MAX = 0.5


def lstsq_scaled(A: FloatArray, y: FloatArray) -> FloatArray:
    """Least squares with the columns scaled to unit norm for the solve (torques, angles and
    heat differ by orders of magnitude), by a complete orthogonal factorisation (LAPACK
    ``gelsy``; minimum norm where columns are dependent). Not by SVD (``gelsd``): on these
    right-hand sides (the upper equation's ``k_m u``, thousands of times its residual) its
    solution wanders by 1e-6 relative when an unrelated column changes, which the finite
    differences of the shape fit read as a slope."""
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    if A.shape[0] == 0:
        return np.zeros(A.shape[1])
    cond = np.finfo(float).eps * max(A.shape)  # numpy's rank tolerance
    return scipy_lstsq(A / scale, y, cond=cond, lapack_driver="gelsy", check_finite=False
                       )[0] / scale


#: Relative margin by which an active constraint is kept inside when rounding left the solution
#: a hair outside (so that no model is outside what :class:`stickslip.model.Parameters`
#: accepts).
_CONSTRAINT_MARGIN = 1e-9


#: A shared column whose norm the projection of the runs' own columns cuts below this fraction
#: is spanned by them (:func:`_project_out_per_run`).
_PROJECTED_MIN = 1e-6


def _project_out_per_run(A: FloatArray, y: FloatArray, row_run: npt.NDArray[np.int64],
                         column_run: npt.NDArray[np.int64]):
    """The shared columns and right-hand side with each run's own columns projected out of
    its rows (:func:`lstsq_per_run`), and per run its rows, columns and orthonormal basis; None
    when the projection leaves a shared column next to nothing (:data:`_PROJECTED_MIN`): the
    runs' own columns then span it (a break-away level where each run has one break-away),
    and only the one solve's minimum norm keeps it at a size the other runs can use."""
    shared = np.flatnonzero(column_run < 0)
    As, yr = A[:, shared].copy(), y.astype(float).copy()
    own: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], FloatArray]] = []
    for k in np.unique(column_run[column_run >= 0]):
        rows, cols = np.flatnonzero(row_run == k), np.flatnonzero(column_run == k)
        L = A[np.ix_(rows, cols)]
        U, sv, _ = np.linalg.svd(L / np.maximum(np.linalg.norm(L, axis=0), 1e-300),
                                 full_matrices=False)
        if sv.size and sv[0] > 0:
            Q = U[:, sv > 1e-10 * sv[0]]
            As[rows] -= Q @ (Q.T @ As[rows])
            yr[rows] -= Q @ (Q.T @ yr[rows])
            own.append((rows, cols, Q))
    before = np.linalg.norm(A[:, shared], axis=0)
    if np.any(np.linalg.norm(As, axis=0) < _PROJECTED_MIN * before):
        return None
    return shared, As, yr, own


def _with_per_run(A: FloatArray, y: FloatArray, shared: npt.NDArray[np.int64],
                  x_shared: FloatArray, own) -> FloatArray:
    """The whole solution: the shared coefficients, then each run's own on its rows."""
    x = np.zeros(A.shape[1])
    x[shared] = x_shared
    for rows, cols, _ in own:
        x[cols] = lstsq_scaled(A[np.ix_(rows, cols)], y[rows] - A[rows][:, shared] @ x_shared)
    return x


def lstsq_per_run(A: FloatArray, y: FloatArray, row_run: npt.NDArray[np.int64],
                  column_run: npt.NDArray[np.int64]) -> FloatArray:
    """:func:`lstsq_scaled` for a design whose columns of ``column_run`` ``k >= 0`` (a run's
    own coefficients) are 0 outside the rows of ``row_run == k``: each run's columns projected
    out of its rows, the shared coefficients (``column_run`` -1) solved on what is left, then
    each run's own on its rows. The same solution as one solve, at a cost linear in the runs
    instead of quadratic (a ripple per run adds some hundred columns)."""
    projected = _project_out_per_run(A, y, row_run, column_run)
    if projected is None:
        return lstsq_scaled(A, y)
    shared, As, yr, own = projected
    return _with_per_run(A, y, shared, lstsq_scaled(As, yr), own)


def constrained_lstsq(A: FloatArray, y: FloatArray, G: FloatArray | None = None,
                      h: FloatArray | None = None,
                      per_run: tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None = None
                      ) -> FloatArray:
    """``min |A x - y|`` subject to ``G x >= h``: the unconstrained solution
    (:func:`lstsq_scaled`, or :func:`lstsq_per_run` with ``per_run = (row_run, column_run)``)
    when it satisfies the constraints (with ``per_run``, the solution of the constraints on
    the shared coefficients, where it satisfies the others), else the exact solution of the
    inequality-constrained problem (Lawson & Hanson, *Solving Least Squares Problems*, 1974,
    ch. 23: LSI to least distance to NNLS), with the columns scaled to unit norm (and, should
    rounding leave an active constraint a hair outside, solved again a relative 1e-9 inside).
    Columns the rows do not determine (rank-revealing QR) are set to 0. Infeasible
    constraints (only possible among held values) leave the unconstrained solution, which the
    stage then reports as not valid."""
    projected = None if per_run is None else _project_out_per_run(A, y, *per_run)
    if projected is None:
        x = lstsq_scaled(A, y)
    else:
        shared, As, yr, own = projected
        x = _with_per_run(A, y, shared, lstsq_scaled(As, yr), own)
    if G is None or not len(G) or np.all(G @ x >= h):
        return x
    if per_run is not None and projected is not None:
        # The constraints on the shared coefficients alone, each run's own left free (they
        # only keep a ripple below its bound, rarely active): a relaxation whose solution,
        # where it satisfies every constraint, is the whole problem's, at the cost of the
        # shared columns.
        alone = ~np.any(G[:, per_run[1] >= 0] != 0, axis=1)
        relaxed = _with_per_run(A, y, shared, constrained_lstsq(As, yr, G[alone][:, shared],
                                                                h[alone]), own)
        if np.all(G @ relaxed >= h):
            return relaxed
    from scipy.linalg import qr, solve_triangular
    from scipy.optimize import nnls

    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    Q, R, piv = qr(A / scale, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > 1e-10 * d[0])) if d.size and d[0] > 0 else 0
    if rank == 0:
        return x
    cols = piv[:rank]
    R1, f = R[:rank, :rank], Q[:, :rank].T @ y
    # z = R1 xs - f: min |z| subject to E z >= g, E = G_s R1^-1, g = h - E f; each row and the
    # whole problem scaled to order 1 (the NNLS residual's last element is ~1 / (1 + |z|^2)).
    E = solve_triangular(R1, (G[:, cols] / scale[cols]).T, trans="T").T
    row = np.linalg.norm(E, axis=1)
    on = row > 0
    if np.any(h[~on] > 0):  # a violated constraint on columns the rows do not determine
        log.warning("constrained least squares: the constraints are infeasible")
        return x
    out, margin = x, np.zeros_like(h)
    for rel in (_CONSTRAINT_MARGIN, 1e3 * _CONSTRAINT_MARGIN):
        g = (h + margin) - E @ f
        En, gn = E[on] / row[on, None], g[on] / row[on]
        c = float(np.max(np.abs(gn))) if gn.size else 0.0
        if c == 0.0:
            break
        M = np.vstack([En.T, gn[None, :] / c])
        e = np.zeros(rank + 1)
        e[-1] = 1.0
        u, _ = nnls(M, e, maxiter=50 * M.shape[1])
        res = M @ u - e
        if np.linalg.norm(res) < 1e-10:
            log.warning("constrained least squares: the constraints are infeasible")
            return x
        out = np.zeros(A.shape[1])
        out[cols] = solve_triangular(R1, f - c * res[:rank] / res[-1]) / scale[cols]
        if np.all(G @ out >= h):
            break
        # rounding left it a hair outside: again, kept inside by a margin of its own size
        margin = rel * (np.abs(G) @ np.abs(out) + np.abs(h))
    return out


def cluster_covariance(J: FloatArray, r: FloatArray, clusters: npt.NDArray[np.int64]
                       ) -> FloatArray:
    """Cluster-robust (sandwich) covariance of least-squares estimates with Jacobian ``J`` and
    residuals ``r``: residuals within a cluster (a run) may be correlated, clusters not."""
    scale = np.linalg.norm(J, axis=0)
    scale[scale == 0] = 1.0
    Js = J / scale
    bread = np.linalg.pinv(Js.T @ Js)
    meat = np.zeros_like(bread)
    for k in np.unique(clusters):
        g = Js[clusters == k].T @ r[clusters == k]
        meat += np.outer(g, g)
    n = len(np.unique(clusters))
    small_sample = n / max(n - 1, 1)
    return small_sample * (bread @ meat @ bread) / np.outer(scale, scale)


@dataclass
class Fit:
    """A model fitted on some runs: its parameters and residuals on every row.

    ``names``, ``x``: the free coefficients as fitted (those of the lower disc's and the
    break-away equations as ratios to ``k_theta``, see :class:`Fitter`); ``physical``: every
    coefficient in its own units, held ones at their held values; ``covariance``: of the
    physical free coefficients and ``nl``, computed when first read (by ``covariance_of``;
    None when the fit was asked for none).
    """

    model: Model
    names: list[str]
    x: FloatArray
    nl: dict[str, float]
    residuals: dict[str, FloatArray]  # per block, weighted, every row (fitted or not)
    cost: float  # weighted sum of squares on the fitted rows
    nl_names: list[str] = field(default_factory=list)  # the fitted nonlinear parameters
    physical: dict[str, float] = field(default_factory=dict)
    # Most fits' standard errors are never read (a test needs its held-out sums, not its
    # errors): the sandwich is left until they are.
    covariance_of: Callable[[], FloatArray] | None = field(default=None, repr=False,
                                                           compare=False)

    @functools.cached_property
    def covariance(self) -> FloatArray | None:
        """Of (physical x, nl), cluster-robust by run."""
        return None if self.covariance_of is None else self.covariance_of()

    def value(self, name: str) -> float:
        if name in self.physical:
            return float(self.physical[name])
        if name in self.nl:
            return math.exp(self.nl[name])
        return 0.0

    def standard_error(self, name: str) -> float:
        if self.covariance is None:
            return float("nan")
        if name in self.names:
            k = self.names.index(name)
            return float(math.sqrt(max(self.covariance[k, k], 0.0)))
        if name in self.nl_names:
            k = len(self.names) + self.nl_names.index(name)
            # The fit is in log tau: d tau = tau d log tau.
            return float(math.exp(self.nl[name]) * math.sqrt(max(self.covariance[k, k], 0.0)))
        return float("nan")


class Fitter:
    """Weighted variable-projection fits of models to an :class:`Observations`.

    **Scale.** The lower disc's and the break-away equations have no input: measured in
    torque, their residual shrinks with the lower disc's whole parameter scale (``k_theta``
    and ``J_A``, ``T_cl``, ... in proportion), which only the upper equation fixes. Where that
    one determines ``k_theta`` weakly (friction without a Stribeck drop: no stick-slip, the
    discs near equilibrium), any freedom in the upper equation (a generic term, string damping)
    would buy a smaller ``k_theta`` and with it an apparent held-out gain in the lower
    equations. So those equations are fitted divided by ``k_theta`` (times the constant
    ``k_ref``, the upper equation's own ``k_theta``, to keep newton metres): a residual in
    twist, which no choice of scale changes. Their coefficients are fitted as ``p k_ref /
    k_theta`` and converted back (:meth:`_physical`); ``c_theta``, which acts in both
    equations, and held coefficients enter the lower ones at ``k_theta = k_ref`` (a model's
    ``k_theta`` moves off ``k_ref`` only where a term of its own enters the upper equation,
    string damping or the generic ones, and then by a fraction of a percent).

    **Held parameters.** ``held`` (paper name -> ``{"value", "reason", "source"}``, e.g. from
    the ``undetermined`` entries of ``params.json``) stay at their values in every fit; so do
    the directions the design does not determine (:data:`SINGULAR_THRESHOLD`, zero columns)
    and a Stribeck shape with nothing to shape (:data:`SHAPE_SE_MAX`), which are added to
    ``held`` with ``source: "design"`` and the reason (:attr:`identifiability`).

    **Validity.** Every linear solve respects :func:`constraints` (:func:`constrained_lstsq`),
    the nonlinear parameters their ranges.
    """

    def __init__(self, obs: Observations, start: Mapping[str, float],
                 held: Mapping[str, Mapping[str, Any]] | None = None):
        self.obs = obs
        self.start = dict(start)
        self.weights = {"upper": 1.0, "lower": 1.0, "breakaway": 1.0}
        self.ref: ReferenceFriction | None = None
        self.held: dict[str, dict[str, Any]] = {n: dict(e) for n, e in (held or {}).items()}
        self.identifiability: dict[str, Any] = {
            "singular_value_threshold": SINGULAR_THRESHOLD, "shape_se_max": SHAPE_SE_MAX}
        self.k_ref = self._upper_k_theta()
        self._kept: dict[tuple[Any, ...], Any] | None = None  # (:meth:`_once`)
        # A shape with nothing to shape is held before its (then ill-posed) fit.
        self._hold_shape_if_undetermined(self._shape_check({n: self._default(n)
                                                             for n in SHAPE.values()}), False)
        nominal = self.fit(Model())
        # Block weights from the nominal fit's RMS residuals (fixed from here on, so every
        # model is scored on the same scale), then what the weighted design does not
        # determine, then the reference friction shape.
        for b, r in nominal.residuals.items():
            rms = float(np.sqrt(np.mean(r**2))) if r.size else 1.0
            self.weights[b] = 1.0 / rms if rms > 0 else 1.0
        self._hold_undetermined_directions(nominal.nl)
        self.nominal = self.fit(Model())
        if self._hold_shape_if_undetermined(self._shape_check(self.nominal.nl), True):
            self.nominal = self.fit(Model())
        self.ref = ReferenceFriction(obs, self.values(self.nominal))
        self._kept = {}

    def _once(self, key: tuple[Any, ...], compute: Callable[[], Any]) -> Any:
        """``compute()``, kept under ``key`` once the fitter is built (its held parameters,
        weights and reference fixed from then on): the curve's recheck fits and scores again
        the model selected before it."""
        if self._kept is None:
            return compute()
        if key not in self._kept:
            self._kept[key] = compute()
        return self._kept[key]

    # -- held parameters ---------------------------------------------------------------------
    @property
    def _held_linear(self) -> dict[str, float]:
        return {n: float(e["value"]) for n, e in self.held.items() if n not in SHAPE}

    @property
    def _held_nl(self) -> dict[str, float]:
        return {SHAPE[n]: math.log(float(e["value"])) for n, e in self.held.items()
                if n in SHAPE}

    def _held_value(self, name: str) -> float:
        """The value a coefficient the design does not determine is held at: the identified
        one (``start``); else 0 for the asymmetries and the break-away nuisances, Table 1 for
        the rest."""
        if name in self.start and name in PAPER_PARAMETERS:
            return float(self.start[name])
        if name in ("dT_su", "db_u") or name not in PAPER_PARAMETERS:
            return 0.0
        return float(getattr(NOMINAL, name))

    def _upper_k_theta(self) -> float:
        """``k_ref``: ``k_theta`` held, or from the upper equation alone (nominal terms)."""
        if "k_theta" in self.held:
            return float(self.held["k_theta"]["value"])
        names, A, y = design(self.obs, Model(), {n: self._default(n) for n in SHAPE.values()},
                             None)
        fixed = self._held_linear
        free = [n for n in UPPER_COEFFICIENTS if n not in fixed]
        Au = A["upper"]
        yu = y["upper"] - sum((Au[:, names.index(n)] * v for n, v in fixed.items()
                               if n in names), np.zeros(len(y["upper"])))
        if Au.shape[0] > len(free):
            x = lstsq_scaled(Au[:, [names.index(n) for n in free]], yu)
            k = float(x[free.index("k_theta")])
            if k > 0:
                return k
        return float(self.start.get("k_theta", NOMINAL.k_theta))

    def _hold(self, name: str, reason: str) -> None:
        value = self._held_value(name) if name not in SHAPE else float(
            self.start.get(name, getattr(NOMINAL, name)))
        self.held[name] = {"value": value, "reason": reason, "source": "design"}
        log.info("%s: %s held at %.6g (%s)", self.obs.condition, name, value, reason)

    def _hold_undetermined_directions(self, nl: Mapping[str, float]) -> None:
        """Hold the coefficients whose columns are zero or that make the column-scaled
        weighted design of the nominal model (nearly) singular (:data:`SINGULAR_THRESHOLD`)."""
        while True:
            names, Aw, _, _, _, _, _ = self.system(Model(), nl)
            if not names or Aw.shape[0] == 0:
                break
            norms = np.linalg.norm(Aw, axis=0)
            zero = [n for n, s in zip(names, norms, strict=True) if not s > 0]
            for n in zero:
                self._hold(n, "no equation involves it in these data (e.g. no slip or "
                              "break-away in that direction)")
            if zero:
                continue
            _, sv, Vt = np.linalg.svd(Aw / norms, full_matrices=False)
            rel = sv / sv[0]
            self.identifiability["smallest_singular_values"] = [float(s) for s in rel[-3:]]
            if rel[-1] >= SINGULAR_THRESHOLD:
                break
            v = np.abs(Vt[-1])
            part = [n for n, c in zip(names, v, strict=True) if c >= 0.3 * v.max()]
            pick = next((n for n in _HOLD_FIRST if n in part),
                        names[int(np.argmax(v))])
            others = ", ".join(n for n in part if n != pick) or "the others"
            self._hold(pick, f"its column is a combination of those of {others} in these data "
                             f"(singular value {rel[-1]:.1e} of the column-scaled design, "
                             f"threshold {SINGULAR_THRESHOLD:g})")

    def _shape_check(self, nl: Mapping[str, float]) -> dict[str, Any]:
        """Standard errors of the Stribeck shape (logarithms) at ``nl``, cluster-robust, with
        the linear coefficients refitted; the Stribeck drop with its standard error."""
        free = [n for n in SHAPE.values() if n not in self._held_nl]
        if not free:
            return {}
        model = Model()
        names, Aw, yw, _, _, G, h = self.system(model, nl)
        rows = self._slip_rows()
        x = constrained_lstsq(Aw, yw, G, h)
        r = Aw @ x - yw
        cols = [Aw]
        for n in free:
            nl2 = dict(nl)
            nl2[n] += 1e-4
            _, Aw2, yw2, _, _, _, _ = self.system(model, nl2)
            cols.append(((Aw2 @ x - yw2) - r)[:, None] / 1e-4)
        J = np.hstack(cols)[rows]
        cov = cluster_covariance(J, r[rows], self.row_runs()[rows])
        k = len(names)
        shape_cov = cov[k:, k:]
        phys = self._physical(names, x)
        drop = phys.get("T_sl", 0.0) - phys.get("T_cl", 0.0)
        grad = np.zeros(len(names))  # d drop / d coefficients (at k_theta = k_ref)
        for n, sign in (("T_sl", 1.0), ("T_cl", -1.0)):
            if n in names:
                grad[names.index(n)] = sign
        drop_se = float(math.sqrt(max(grad @ cov[:k, :k] @ grad, 0.0)))
        at_edge = [n for n in free if min(abs(nl[n] - math.log(b)) for b in NONLINEAR_BOUNDS[n])
                   < 1e-3]
        return {"free": free, "cov": shape_cov, "drop": drop, "drop_se": drop_se,
                "at_edge": at_edge,
                "se": {n: float(math.sqrt(max(shape_cov[i, i], 0.0)))
                       for i, n in enumerate(free)}}

    def _hold_shape_if_undetermined(self, check: Mapping[str, Any], fitted: bool) -> bool:
        """Hold the Stribeck shape where it is not determined, at the identified values; True
        if anything was held. Before the shape is fitted (``fitted`` False): the whole shape
        when the drop is nil (within 2 standard errors), which would leave its fit ill-posed.
        After: a direction with a standard error above :data:`SHAPE_SE_MAX`, or at the edge
        of its range."""
        if not check:
            return False
        name_of = {v: k for k, v in SHAPE.items()}
        drop, drop_se = check["drop"], check["drop_se"]
        self.identifiability["stribeck_drop"] = float(drop)
        self.identifiability["stribeck_drop_standard_error"] = drop_se
        free = check["free"]
        why: dict[str, str] = {}
        if not fitted:
            if abs(drop) < 2.0 * drop_se:
                why = {n: f"nil within 2 standard errors ({drop_se:.2g} N m)" for n in free}
        else:
            self.identifiability["shape_standard_error"] = {
                f"log {name_of[n]}": s for n, s in check["se"].items()}
            w, V = np.linalg.eigh(np.asarray(check["cov"]))
            se = np.sqrt(np.maximum(w, 0.0))  # ascending
            why = {n: "the fit ran to the edge of its range" for n in check["at_edge"]}
            if not why and se[-1] > SHAPE_SE_MAX:
                if se[0] > SHAPE_SE_MAX:  # no direction determined: the whole shape
                    pick = free
                else:  # one direction: the parameter that dominates it
                    pick = [free[int(np.argmax(np.abs(V[:, -1])))]]
                why = {n: f"standard error of its logarithm {check['se'][n]:.2g} > "
                          f"{SHAPE_SE_MAX:g}" for n in pick}
        for n, text in why.items():
            self._hold(name_of[n], f"Stribeck drop T_sl - T_cl = {drop:.3g} N m: the shape is "
                                   f"not determined by these data ({text})")
        return bool(why)

    # -- fitting -------------------------------------------------------------------------------
    def values(self, fit: Fit) -> dict[str, float]:
        """The model's parameters in the paper's names (``dT_l = T_sl - T_cl``), held ones at
        their held values."""
        v = {n: fit.value(n) for n in fit.physical}
        v["omega_sl"] = math.exp(fit.nl["log_omega_sl"])
        v["delta_sl"] = math.exp(fit.nl["log_delta_sl"])
        for n, e in self.held.items():
            if n in v:
                v[n] = float(e["value"])
        v["dT_l"] = v["T_sl"] - v["T_cl"]
        return v

    def _physical(self, names: Sequence[str], x: FloatArray) -> dict[str, float]:
        """Every coefficient in its own units (:class:`Fitter`: lower-equation coefficients
        were fitted as ``p k_ref / k_theta``), held ones at their values."""
        v = dict(zip(names, map(float, x), strict=True))
        k = v.get("k_theta", self._held_linear.get("k_theta", self.k_ref))
        f = k / self.k_ref
        out = {n: val if _in_upper(n) else val * f for n, val in v.items()}
        out.update(self._held_linear)
        return out

    def _physical_jacobian(self, names: Sequence[str], x: FloatArray) -> FloatArray:
        """d physical / d fitted, for the free coefficients."""
        n = len(names)
        T = np.eye(n)
        k = float(x[names.index("k_theta")]) if "k_theta" in names else self._held_linear.get(
            "k_theta", self.k_ref)
        for j, name in enumerate(names):
            if not _in_upper(name):
                T[j, j] = k / self.k_ref
                if "k_theta" in names:
                    T[j, names.index("k_theta")] = x[j] / self.k_ref
        return T

    def system(self, model: Model, nl: Mapping[str, float]):
        """The weighted system of the free coefficients: lower and break-away equations divided
        by ``k_theta`` (times ``k_ref``), held coefficients on the right-hand side, and the
        constraints ``G x >= h``."""
        names, A, y = design(self.obs, model, nl, self.ref)
        held = {n: v for n, v in self._held_linear.items() if n in names}
        k = names.index("k_theta")
        A = {b: a.copy() for b, a in A.items()}
        y = {b: np.asarray(v, float).copy() for b, v in y.items()}
        for b in ("lower", "breakaway"):
            y[b] -= A[b][:, k] * self.k_ref
            A[b][:, k] = 0.0
        for n, v in held.items():
            j = names.index(n)
            for b in A:
                y[b] -= A[b][:, j] * v
        free = [n for n in names if n not in held]
        idx = [names.index(n) for n in free]
        blocks = list(A)
        Aw = np.vstack([A[b][:, idx] * self.weights[b] for b in blocks])
        yw = np.concatenate([y[b] * self.weights[b] for b in blocks])
        sizes = [A[b].shape[0] for b in blocks]
        rows, rhs = [], []
        column = {n: j for j, n in enumerate(free)}
        for coef, bound in constraints(self.obs, model, nl, self.ref):
            row = np.zeros(len(free))
            for n, c in coef.items():
                if n in column:
                    row[column[n]] = c
            if not np.any(row):
                continue
            rows.append(row)
            rhs.append(bound - sum(c * held[n] for n, c in coef.items() if n in held))
        G = np.array(rows).reshape(len(rows), len(free))
        return free, Aw, yw, blocks, sizes, G, np.array(rhs)

    def row_units(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Each row's test unit (index) and each unit's run."""
        codes = np.concatenate([blk.unit for blk in self.obs.blocks().values()])
        uniq, index = np.unique(codes, return_inverse=True)
        return index, uniq // 1_000_000

    def row_runs(self) -> npt.NDArray[np.int64]:
        return np.concatenate([blk.run for blk in self.obs.blocks().values()])

    def _slip_rows(self, model: Model | None = None,
                   keep: npt.NDArray[np.bool_] | None = None) -> npt.NDArray[np.bool_]:
        """The rows the nonlinear parameters are fitted to: the lower disc's slip equations,
        where the physics is clean. The upper equation does not depend on them (its residual
        would only dilute the fit's convergence test); the break-aways (read late by the
        encoder, see observations()) would pull them, and enter only for the dwell time
        constant, which lives there alone."""
        rows = np.ones(self.row_runs().size, bool) if keep is None else keep.copy()
        n_up, n_bk = self.obs.upper.size, self.obs.breakaway.size
        rows[:n_up] = False
        if model is None or not any(e.fits_at_breakaway for e in effects_of(model)):
            rows[rows.size - n_bk:] = False
        return rows

    def fit(self, model: Model, runs: npt.NDArray[np.bool_] | None = None,
            nl0: Mapping[str, float] | None = None, covariance: bool = False) -> Fit:
        """Fit ``model`` on the rows of ``runs`` (a mask over runs; default all); with
        ``covariance``, its standard errors (:class:`Fit`)."""
        if runs is None and nl0 is None:
            return self._once(("fit", model, covariance),
                              lambda: self._fit(model, None, None, covariance))
        return self._fit(model, runs, nl0, covariance)

    def _fit(self, model: Model, runs: npt.NDArray[np.bool_] | None,
             nl0: Mapping[str, float] | None, covariance: bool) -> Fit:
        rr = self.row_runs()
        keep = np.ones(rr.size, bool) if runs is None else runs[rr]
        fixed_nl = {n: v for n, v in self._held_nl.items() if n in model.nonlinear}
        nl_names = [n for n in model.nonlinear if n not in fixed_nl]

        def solve(z):
            nl = {**fixed_nl, **dict(zip(nl_names, z, strict=True))}
            names, Aw, yw, blocks, sizes, G, h = self.system(model, nl)
            x = constrained_lstsq(Aw[keep], yw[keep], G, h, _per_run(names, rr[keep]))
            return names, x, Aw @ x - yw, blocks, sizes

        shape_rows = self._slip_rows(model, keep)
        z = np.zeros(0)
        if nl_names:
            if nl0 is None:
                z = self._start(model, nl_names, solve, shape_rows)
            else:
                z = np.array([nl0.get(n, self._default(n)) for n in nl_names])
            lo = np.log([NONLINEAR_BOUNDS[n][0] for n in nl_names])
            hi = np.log([NONLINEAR_BOUNDS[n][1] for n in nl_names])
            z = np.clip(z, lo + 1e-9, hi - 1e-9)
            z = least_squares(lambda zz: solve(zz)[2][shape_rows], z, bounds=(lo, hi),
                              method="trf", x_scale=1.0, diff_step=1e-4,
                              max_nfev=400 if nl0 is None else 25).x
        names, x, r, blocks, sizes = solve(z)
        nl = {**fixed_nl, **dict(zip(nl_names, map(float, z), strict=True))}
        res, k = {}, 0
        for b, n in zip(blocks, sizes, strict=True):
            res[b] = r[k:k + n]
            k += n
        fit = Fit(model, names, x, nl, res, float(np.sum(r[keep] ** 2)), nl_names=nl_names,
                  physical=self._physical(names, x))
        if covariance:
            fit.covariance_of = functools.partial(self._covariance, model, fit, keep)
        return fit

    def _default(self, name: str) -> float:
        """Start of a nonlinear parameter: held value; the shape as identified; a time
        constant in the middle of its grid."""
        if name in self._held_nl:
            return self._held_nl[name]
        if name in SHAPE.values():
            return math.log(self.start[name.removeprefix("log_")])
        return math.log(NONLINEAR_STARTS[name][len(NONLINEAR_STARTS[name]) // 2])

    def _start(self, model: Model, nl_names: Sequence[str], solve, keep) -> FloatArray:
        """Start of a fit: the nominal model's shape from the best of the identified one and a
        small grid (so that a poor identification, or a rising friction curve, does not leave
        the fit in a local minimum); every other model's from the nominal fit; each extra time
        constant from the best of a few."""
        z = np.array([self._default(n) for n in nl_names])
        shape = [k for k, n in enumerate(nl_names) if n in SHAPE.values()]
        nominal = getattr(self, "nominal", None)
        if model.extensions and nominal is not None:
            for k in shape:
                z[k] = nominal.nl[nl_names[k]]
        elif shape:
            trials = [z]
            for point in itertools.product(*(SHAPE_GRID[nl_names[k]] for k in shape)):
                zz = z.copy()
                zz[shape] = np.log(point)
                trials.append(zz)
            costs = [float(np.sum(solve(zz)[2][keep] ** 2)) for zz in trials]
            z = trials[int(np.argmin(costs))]
        for k, n in enumerate(nl_names):
            if NONLINEAR_STARTS[n] is None:
                continue
            best = math.inf
            for v in NONLINEAR_STARTS[n]:
                zz = z.copy()
                zz[k] = math.log(v)
                cost = float(np.sum(solve(zz)[2][keep] ** 2))
                if cost < best:
                    best, zbest = cost, zz
            z = zbest
        return z

    def _covariance(self, model: Model, fit: Fit, keep) -> FloatArray:
        """Cluster-robust (by run) sandwich covariance of the physical ``(x, nl)``: residuals
        within a run are correlated, runs nearly independent."""
        names, Aw, yw, _, _, _, _ = self.system(model, fit.nl)
        cols = [Aw]
        for n in fit.nl_names:
            nl = dict(fit.nl)
            nl[n] += 1e-4
            _, Aw2, yw2, _, _, _, _ = self.system(model, nl)
            cols.append(((Aw2 @ fit.x - yw2) - (Aw @ fit.x - yw))[:, None] / 1e-4)
        cov = cluster_covariance(np.hstack(cols)[keep], (Aw @ fit.x - yw)[keep],
                                 self.row_runs()[keep])
        T = np.eye(cov.shape[0])
        T[:len(names), :len(names)] = self._physical_jacobian(names, fit.x)
        return T @ cov @ T.T

    def coefficient_from_block(self, fit: Fit, name: str, block: str) -> tuple[float, float]:
        """A coefficient of ``fit`` that acts in the upper and the lower equation, and its
        standard error, from ``block``'s equation alone (its column off in the other)."""
        names, Aw, yw, blocks, sizes, _, _ = self.system(fit.model, fit.nl)
        k = names.index(name)
        other = blocks.index("lower" if block == "upper" else "upper")
        first = int(sum(sizes[:other]))
        Aw[first:first + sizes[other], k] = 0.0
        x = lstsq_scaled(Aw, yw)
        cov = cluster_covariance(Aw, Aw @ x - yw, self.row_runs())
        return float(x[k]), float(math.sqrt(max(cov[k, k], 0.0)))

    def cross_validate(self, model: Model, folds: int, nl: Mapping[str, float]) -> FloatArray:
        """Held-out weighted sums of squares, per test unit (rows: stretches of ``unit_s`` of a
        run, :meth:`row_units`) and block (columns, in :data:`BLOCKS` order): each run predicted
        by the linear parameters fitted on the folds without it. The nonlinear parameters stay
        at ``nl`` (from all runs): two or three numbers fitted on thousands of equations leak
        next to nothing into the held-out rows, and refitting them per fold would multiply the
        cost.

        Coefficients fitted per run (:func:`stickslip.effects.per_run_name`: a run's own
        ripple phase) cannot come from other runs: a held-out run's are **cross-fitted within
        it** (:meth:`_cross_fit_per_run`), so no row is predicted by coefficients fitted to
        it."""
        return self._once(("held_out", model, folds, tuple(sorted(nl.items()))),
                          lambda: self._cross_validate(model, folds, nl))

    def _cross_validate(self, model: Model, folds: int, nl: Mapping[str, float]
                        ) -> FloatArray:
        names, Aw, yw, blocks, sizes, G, h = self.system(model, nl)
        rr = self.row_runs()
        units, unit_run = self.row_units()
        block_of = np.repeat(np.arange(len(blocks)), sizes)
        n = self.obs.n_runs
        fold_of = np.arange(n) % folds
        out = np.zeros((unit_run.size, len(blocks)))
        own_run = _column_runs(names)
        for f in range(min(folds, n)):
            train = (fold_of != f)[rr]
            r = Aw @ constrained_lstsq(Aw[train], yw[train], G, h, _per_run(names, rr[train])
                                       ) - yw
            held = ~train
            if np.any(own_run >= 0):
                r = self._cross_fit_per_run(Aw, r, G, h, own_run, held)
            np.add.at(out, (units[held], block_of[held]), r[held] ** 2)
        out.flags.writeable = False  # kept (:meth:`_once`): shared by whoever asks again
        return out

    def _cross_fit_per_run(self, Aw: FloatArray, r: FloatArray, G: FloatArray, h: FloatArray,
                           own_run: npt.NDArray[np.int64], held: npt.NDArray[np.bool_]
                           ) -> FloatArray:
        """The held-out residuals ``r`` (per-run coefficients of the held-out runs at 0) with
        each held-out run's own coefficients fitted on the stretches of one parity (the test
        units' stretches of ``unit_s``, alternately) and predicting the other, and the other
        way round, the other coefficients as fitted on the training runs. A run of one stretch
        keeps ``r``: nothing of it is left to fit its coefficients on."""
        rr = self.row_runs()
        codes = np.concatenate([blk.unit for blk in self.obs.blocks().values()])
        parity = (codes % 1_000_000) % 2
        out = r.copy()
        for k in np.unique(rr[held]):
            cols = np.flatnonzero(own_run == k)
            if not cols.size:
                continue
            others = np.ones(G.shape[1], bool)
            others[cols] = False
            own_g = ~np.any(G[:, others] != 0, axis=1) if G.size else np.zeros(0, bool)
            rows = held & (rr == k)
            for p in (0, 1):
                fit_on, predict = rows & (parity != p), rows & (parity == p)
                if not fit_on.any() or not predict.any():
                    continue
                c = constrained_lstsq(Aw[fit_on][:, cols], -r[fit_on], G[own_g][:, cols],
                                      h[own_g])
                out[predict] = r[predict] + Aw[predict][:, cols] @ c
        return out


def _column_runs(names: Sequence[str]) -> npt.NDArray[np.int64]:
    """Each coefficient's run when it is fitted per run (:func:`run_of_name`), else -1."""
    return np.array([-1 if (k := run_of_name(c)) is None else k for c in names], dtype=np.int64)


def _per_run(names: Sequence[str], row_run: npt.NDArray[np.int64]
             ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]] | None:
    """``per_run`` of :func:`constrained_lstsq` for a design with coefficients fitted per run,
    else None."""
    column_run = _column_runs(names)
    return (row_run, column_run) if np.any(column_run >= 0) else None


def _in_upper(name: str) -> bool:
    """Whether a coefficient is fitted in its own units (:class:`Fitter`)."""
    return name in UPPER_COEFFICIENTS or name in _BOTH_EQUATIONS or name.startswith("g_upper")
