"""Time series, phase portraits and stick figures of trajectories."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_trajectory", "plot_phase_portrait", "plot_snapshots"]

_IMPACT_STYLE = {"heel_strike": dict(color="0.3", ls="-", lw=0.8),
                 "knee_strike": dict(color="tab:red", ls=":", lw=0.8)}


def _segments(traj):
    """Index ranges of the continuous pieces (split where an impact repeats a time)."""
    cut = np.flatnonzero(np.diff(traj.t) == 0.0) + 1
    edges = np.concatenate([[0], cut, [len(traj.t)]])
    return [(edges[i], edges[i + 1]) for i in range(len(edges) - 1) if edges[i + 1] > edges[i]]


def plot_trajectory(traj, names=None, *, ax=None, impacts=True, labels=None, styles=None):
    """Plot state variables against time, one line per variable, impacts marked.

    Parameters
    ----------
    traj : Trajectory
    names : sequence of str, optional
        State variables to plot (default: all).
    ax : matplotlib Axes, optional
    impacts : bool
        Draw a vertical line at every impact (style by impact kind).
    labels, styles : optional
        Legend labels and line-style dicts per variable.
    """
    if ax is None:
        _, ax = plt.subplots()
    names = list(traj.state_names if names is None else names)
    for k, name in enumerate(names):
        col = traj.state_names.index(name)
        style = dict(styles[k]) if styles else {}
        for j, (a, b) in enumerate(_segments(traj)):
            lab = (labels[k] if labels else name) if j == 0 else None
            line, = ax.plot(traj.t[a:b], traj.x[a:b, col], label=lab, **style)
            style.setdefault("color", line.get_color())
    if impacts:
        seen = set()
        for imp in traj.impacts:
            st = _IMPACT_STYLE.get(imp.kind, dict(color="0.5", ls="--", lw=0.8))
            ax.axvline(imp.t, label=None if imp.kind in seen else imp.kind.replace("_", " "),
                       alpha=0.6, **st)
            seen.add(imp.kind)
    ax.set_xlabel("time")
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_phase_portrait(traj, angle, rate, *, ax=None, jumps=True, label=None, **style):
    """Plot ``rate`` against ``angle``; impact jumps as thin dashed connectors."""
    if ax is None:
        _, ax = plt.subplots()
    i, j = traj.state_names.index(angle), traj.state_names.index(rate)
    line = None
    for k, (a, b) in enumerate(_segments(traj)):
        kw = dict(style)
        if line is not None:
            kw.setdefault("color", line.get_color())
        line, = ax.plot(traj.x[a:b, i], traj.x[a:b, j], label=label if k == 0 else None, **kw)
    if jumps:
        for imp in traj.impacts:
            ax.plot([imp.state_minus[i], imp.state_plus[i]], [imp.state_minus[j], imp.state_plus[j]],
                    ls="--", lw=0.6, color=line.get_color() if line is not None else "0.5")
    ax.set_xlabel(angle)
    ax.set_ylabel(rate)
    return ax


def plot_snapshots(model, traj, *, n=8, ax=None, ground=True, colors=("tab:blue", "tab:orange")):
    """Stick figures of ``model`` at ``n`` instants of ``traj``, in the slope frame.

    Each step is drawn in the frame of its own stance foot, shifted by the
    accumulated step lengths so consecutive steps advance along the slope.
    """
    if ax is None:
        _, ax = plt.subplots()
    offsets = np.zeros(len(traj.t))
    shift = 0.0
    strikes = iter(traj.footfalls)
    nxt = next(strikes, None)
    for k, tk in enumerate(traj.t):
        offsets[k] = shift
        if nxt is not None and tk == nxt.t and k + 1 < len(traj.t) and traj.t[k + 1] == tk:
            shift += model.step_length(nxt.state_minus)
            nxt = next(strikes, None)
    idx = np.linspace(0, len(traj.t) - 1, n).round().astype(int)
    xs = []
    for k in idx:
        pts = model.points(traj.x[k])
        for c, (p0, p1) in enumerate(model.links):
            a, b = pts[p0], pts[p1]
            ax.plot([a[0] + offsets[k], b[0] + offsets[k]], [a[1], b[1]], "-o", ms=2, lw=1.2,
                    color=colors[c % len(colors)], alpha=0.8)
            xs += [a[0] + offsets[k], b[0] + offsets[k]]
    if ground and xs:
        ax.axhline(0.0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("x along slope")
    ax.set_ylabel("y normal to slope")
    return ax
