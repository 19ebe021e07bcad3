"""Figures of friction laws: Fig. 5 (both discs of a parameter set), an identified law with
its measured samples, and the lower-disc laws of several conditions (Figs. 14, 17)."""

from __future__ import annotations

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..model import FrictionLaw, Parameters, friction_torque
from .style import COLORS, label, new_figure, style


def plot_friction_law(
    ax: Axes,
    law: FrictionLaw,
    omega_max: float,
    *,
    color: str,
    n: int = 801,
    disc_label: str = "",
) -> None:
    """Draw the set-valued friction law (eq. 2) of one disc on ``ax``.

    The slip branches ``T_c(omega) sgn(omega)`` for ``omega`` in ``[-omega_max, 0)`` and
    ``(0, omega_max]`` (:func:`stickslip.model.friction_torque`), joined by the vertical segment
    at ``omega = 0`` that is the static interval ``[-T_c(0-), T_c(0+)]``
    (``law.static_limits()``).
    """
    if not omega_max > 0.0:
        raise ValueError(f"omega_max must be > 0 rad/s, got {omega_max!r}")
    tiny = np.nextafter(0.0, 1.0)
    positive = np.linspace(0.0, omega_max, n)
    positive[0] = tiny  # the branch's limit at 0+, T_c(0+)
    negative = -positive[::-1]
    low, high = law.static_limits()
    ax.plot(positive, friction_torque(law, positive), color=color, label=disc_label or None)
    ax.plot(negative, friction_torque(law, negative), color=color)
    ax.plot(
        [0.0, 0.0],
        [low, high],
        color=COLORS["static"],
        linewidth=2.2,
        solid_capstyle="butt",
        label=r"static interval at $\omega = 0$: $[-T_c(0^-),\ T_c(0^+)]$",
    )
    ax.plot(
        [0.0, 0.0],
        [low, high],
        linestyle="none",
        marker="o",
        markersize=3.5,
        color=COLORS["static"],
    )
    ax.axhline(0.0, color="black", linewidth=0.6, zorder=1)
    ax.axvline(0.0, color="black", linewidth=0.6, zorder=1)
    ax.set_xlim(-omega_max, omega_max)


def plot_friction_laws(params: Parameters, omega_max: float = 4.0, n: int = 801) -> Figure:
    """Fig. 5 of the paper: the friction models of the upper (a) and lower (b) disc.

    Parameters
    ----------
    params
        The parameter set; its ``upper_friction`` (eq. 3) and ``lower_friction`` (eq. 4) laws
        are drawn.
    omega_max
        Half-width of the velocity range ``[-omega_max, omega_max]`` [rad/s].
    n
        Number of velocity samples on each slip branch.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels; the static intervals at ``omega = 0`` are drawn as vertical segments.
    """
    with style():
        fig, axes = new_figure(1, 2)
        panels = (
            ("upper", params.upper_friction, r"$\omega_u$", r"$T_{fu}$", "(a) upper disc"),
            ("lower", params.lower_friction, r"$\omega_l$", r"$T_{fl}$", "(b) lower disc"),
        )
        for ax, (disc, law, omega_sym, torque_sym, title) in zip(axes[0], panels, strict=True):
            plot_friction_law(
                ax, law, omega_max, color=COLORS[disc], n=n, disc_label=f"{torque_sym}, slipping"
            )
            ax.set_title(title, loc="left")
            ax.set_xlabel(label(f"angular velocity {omega_sym}", "rad/s"))
            ax.set_ylabel(label(f"friction torque {torque_sym}", "N m"))
        handles = [axes[0, 0].get_lines()[0], axes[0, 1].get_lines()[0], axes[0, 0].get_lines()[2]]
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles))
        fig.suptitle(f"Friction models, parameter set '{params.name}' (eqs. 2-4)")
    return fig


def plot_friction_fit(samples: pd.DataFrame, params: Parameters, omega_max: float | None = None
                      ) -> Figure:
    """Measured lower-disc friction (weak-form samples) and the identified law (Figs. 5b, 14).

    ``samples`` has columns ``omega_l`` [rad/s] and ``T_fl_measured`` [N m] (see
    :func:`stickslip.identify.friction_fit_table`).
    """
    with style():
        fig, axes = new_figure(1, 1)
        fig.set_size_inches(6.0, 3.8)
        ax = axes.flat[0]
        w = samples["omega_l"].to_numpy()
        span = omega_max or max(1.0, float(np.nanmax(np.abs(w))) * 1.05 if w.size else 1.0)
        ax.plot(w, samples["T_fl_measured"], linestyle="none", marker=".", markersize=2.0,
                alpha=0.35, color=COLORS["measured"], label="measured (weak-form windows)")
        plot_friction_law(ax, params.lower_friction, span, color=COLORS["lower"],
                          disc_label="identified law, eq. (4)")
        ax.set_xlabel(label(r"angular velocity $\omega_l$", "rad/s"))
        ax.set_ylabel(label(r"friction torque $T_{fl}$", "N m"))
        ax.set_title(f"lower disc, {params.name}")
        ax.legend(loc="lower right", fontsize="small")
    return fig


def plot_lower_friction_comparison(params_by_condition: dict[str, Parameters],
                                   omega_max: float = 6.0) -> Figure:
    """All conditions' identified lower-disc friction on one plot (cf. Figs. 14, 17)."""
    with style():
        fig, axes = new_figure(1, 1)
        fig.set_size_inches(6.0, 3.8)
        ax = axes.flat[0]
        omega = np.linspace(0.0, omega_max, 600)
        omega[0] = np.nextafter(0.0, 1.0)
        cmap = mpl.colormaps["viridis"].resampled(max(2, len(params_by_condition)))
        for k, (name, p) in enumerate(params_by_condition.items()):
            ax.plot(omega, p.lower_friction.T_c(omega), color=cmap(k), label=name)
        ax.set_xlim(0.0, omega_max)
        ax.set_xlabel(label(r"angular velocity $\omega_l$", "rad/s"))
        ax.set_ylabel(label(r"friction torque $T_{cl}(\omega_l)$", "N m"))
        ax.set_title("identified lower-disc friction of all conditions")
        ax.legend(fontsize="small")
    return fig
