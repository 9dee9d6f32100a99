"""Figures of the kneed walker (Roa, Villegas & Garzon-Alvarado 2007, Figs. 5 and 6)."""
from __future__ import annotations

import matplotlib.pyplot as plt

from .trajectory import plot_phase_portrait, plot_trajectory

__all__ = ["plot_kneed_time_series", "plot_kneed_phase_planes"]

#: The paper's line styles: stance leg solid, thigh dashed, shank dotted.
LINK_STYLES = (dict(ls="-", color="tab:blue"), dict(ls="--", color="tab:orange"),
               dict(ls=":", color="tab:green", lw=1.8))
LINK_LABELS = ("stance leg (1)", "thigh (2)", "shank (3)")


def _time_unit(traj):
    """The trajectory's time unit: its own (SI after ``physical_trajectory``), its
    model's, or the kneed walker's normalized ``sqrt(a1/g)``."""
    return traj.time_unit or getattr(traj.model, "time_unit", "sqrt(a1/g)")


def plot_kneed_time_series(traj, *, axes=None, time_unit=None):
    """Angles (top) and rates (bottom) of the three links against time (Fig. 5).

    ``time_unit`` labels the axes; default the trajectory's (``sqrt(a1/g)``, or ``s``
    for :meth:`~hybridgait.models.KneedWalker.physical_trajectory`).

    Knee strikes and heel strikes are marked by vertical lines (styles of
    :func:`plot_trajectory`); at each heel strike the curves jump because the legs
    swap roles.  Returns the two axes.
    """
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    time_unit = _time_unit(traj) if time_unit is None else time_unit
    ax_a, ax_r = axes
    plot_trajectory(traj, ["th1", "th2", "th3"], ax=ax_a, labels=LINK_LABELS, styles=LINK_STYLES)
    plot_trajectory(traj, ["dth1", "dth2", "dth3"], ax=ax_r, labels=LINK_LABELS, styles=LINK_STYLES)
    ax_a.set_ylabel("angle (rad)")
    ax_r.set_ylabel(f"rate (rad/{time_unit})")
    ax_a.set_xlabel("")
    ax_r.set_xlabel(f"time ({time_unit})")
    return axes


def plot_kneed_phase_planes(traj, *, axes=None, rate_unit=None):
    """Phase planes (angle, rate) of the three links with the impact jumps (Fig. 6).

    ``rate_unit`` labels the rate axes; default from the trajectory's time unit
    (``sqrt(g/a1)``, or ``rad/s`` for a trajectory in SI units).

    The jumps at knee strike and heel strike are drawn as thin dashed connectors
    between the pre- and post-impact states.  Returns the three axes.
    """
    if axes is None:
        _, axes = plt.subplots(1, 3, figsize=(13, 4))
    if rate_unit is None:
        unit = _time_unit(traj)
        rate_unit = "sqrt(g/a1)" if unit == "sqrt(a1/g)" else f"rad/{unit}"
    for k, ax in enumerate(axes):
        plot_phase_portrait(traj, f"th{k + 1}", f"dth{k + 1}", ax=ax, label=LINK_LABELS[k],
                            **LINK_STYLES[k])
        ax.set_title(LINK_LABELS[k])
        ax.set_xlabel(f"th{k + 1} (rad)")
        ax.set_ylabel(f"dth{k + 1} ({rate_unit})")
    return axes
