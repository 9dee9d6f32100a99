"""Bifurcation diagrams, continued branches, stability maps and basins."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

__all__ = ["plot_branch", "plot_diagram", "plot_bifurcations", "plot_stability_map", "plot_basin",
           "plot_multipliers"]

_MEASURES = {"step_time": "step time", "step_length": "step length", "speed": "speed"}
_MARKERS = {"fold": dict(marker="s", color="tab:purple"),
            "period_doubling": dict(marker="o", color="tab:red"),
            "neimark_sacker": dict(marker="D", color="tab:green")}


def _measure(cycle, measure):
    """Per-step values of ``measure`` over the cycle's ``period`` steps."""
    if cycle.steps:
        if measure == "speed":
            return np.array([s.step_length / s.step_time for s in cycle.steps])
        return np.array([getattr(s, measure) for s in cycle.steps])
    return np.array([getattr(cycle, measure)])


def plot_branch(branch, measure="step_time", *, ax=None, per_step=True, color="k", label=None,
                bifurcations=True):
    """Continued branch: solid where stable, dashed where unstable.

    With ``per_step`` a period-k branch draws k curves (one per step of the cycle),
    as brute-force diagrams show them.  Bifurcations are marked (square: fold,
    circle: period doubling, diamond: Neimark-Sacker).
    """
    if measure not in _MEASURES:
        raise ValueError(f"measure must be one of {sorted(_MEASURES)}, got {measure!r}")
    if ax is None:
        _, ax = plt.subplots()
    if len(branch) == 0:
        return ax
    vals = branch.values
    if per_step:
        Y = np.array([_measure(c, measure) for c in branch.cycles])
        # Order the k steps of each cycle consistently along the branch.
        Y = np.sort(Y, axis=1)
    else:
        Y = np.array([getattr(c, measure) for c in branch.cycles])[:, None]
    st = branch.stable
    for k in range(Y.shape[1]):
        ys = Y[:, k]
        for mask, ls in ((st, "-"), (~st, "--")):
            yk = np.where(mask, ys, np.nan)
            # Join stable and unstable pieces at their common point.
            edge = np.flatnonzero(np.diff(mask.astype(int)) != 0)
            for e in edge:
                yk[e] = ys[e] if mask[e] or mask[e + 1] else yk[e]
                yk[e + 1] = ys[e + 1] if mask[e] or mask[e + 1] else yk[e + 1]
            ax.plot(vals, yk, ls=ls, color=color, lw=1.2,
                    label=(label if (k == 0 and ls == "-") else None))
    if bifurcations:
        plot_bifurcations(branch, measure, ax=ax)
    ax.set_xlabel(branch.param)
    ax.set_ylabel(_MEASURES[measure])
    return ax


def plot_bifurcations(branch, measure="step_time", *, ax=None, annotate=True):
    """Mark the detected bifurcations of ``branch`` (and label their parameter values).

    Labels near one already on ``ax`` (from this call or an earlier one, e.g. the
    branches of a period-doubling cascade) are stacked above it instead of printed
    over it.
    """
    if ax is None:
        _, ax = plt.subplots()
    placed = ax.__dict__.setdefault("_hybridgait_bifurcation_labels", [])
    for b in branch.bifurcations:
        ys = _measure(b.cycle, measure)
        ax.plot([b.value] * len(ys), ys, ls="none", ms=6, mfc="none", **_MARKERS[b.kind])
        if annotate:
            (x0, y0), (x1, y1) = ax.dataLim.get_points()
            dx, dy = 0.03 * max(x1 - x0, 1e-300), 0.08 * max(y1 - y0, 1e-300)
            y = float(ys.max())
            near = sum(1 for (u, v) in placed if abs(u - b.value) < dx and abs(v - y) < dy)
            placed.append((b.value, y))
            ax.annotate(f"{b.value:.5g}", (b.value, y), textcoords="offset points",
                        xytext=(2, 6 + 8 * near), fontsize=7, color=_MARKERS[b.kind]["color"])
    return ax


def plot_diagram(diagram, measure="step_time", *, ax=None, s=2, color="0.35", falls=True):
    """Brute-force diagram: every recorded step as a dot; falls marked on the axis."""
    if measure not in _MEASURES:
        raise ValueError(f"measure must be one of {sorted(_MEASURES)}, got {measure!r}")
    if ax is None:
        _, ax = plt.subplots()
    data = {"step_time": diagram.step_time, "step_length": diagram.step_length,
            "speed": diagram.speed}[measure]
    xs = np.concatenate([np.full(len(y), v) for v, y in zip(diagram.values, data)] or [[]])
    ys = np.concatenate([np.asarray(y) for y in data] or [[]])
    ax.scatter(xs, ys, s=s, color=color, lw=0, rasterized=True)
    if falls and diagram.falls.size:
        ax.plot(diagram.falls, np.full(diagram.falls.size, ax.get_ylim()[0]), "x", color="tab:red",
                ms=3, label="falls")
    ax.set_xlabel(diagram.param)
    ax.set_ylabel(_MEASURES[measure])
    return ax


def plot_multipliers(branch, *, ax=None):
    """Moduli of the multipliers along a branch, with the unit level."""
    if ax is None:
        _, ax = plt.subplots()
    M = np.abs(branch.multipliers)
    for k in range(M.shape[1]):
        ax.plot(branch.values, M[:, k], lw=1)
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel(branch.param)
    ax.set_ylabel("|multiplier|")
    return ax


def plot_stability_map(table, x, y, *, ax=None, line=None, title=None):
    """Stability map of a 2-D sweep table: stable, unstable, no cycle.

    ``line`` optionally draws the boundary of a claim, e.g. ``("x", "y")`` for x = y.
    """
    if ax is None:
        _, ax = plt.subplots()
    xs = np.unique(table[x].to_numpy())
    ys = np.unique(table[y].to_numpy())
    code = {"stable": 2, "unstable": 1, "no_cycle": 0}
    Z = np.full((ys.size, xs.size), np.nan)
    for _, r in table.iterrows():
        Z[np.searchsorted(ys, r[y]), np.searchsorted(xs, r[x])] = code.get(r["status"], 0)
    cmap = ListedColormap(["0.85", "tab:orange", "tab:blue"])
    ax.pcolormesh(xs, ys, Z, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    if line == "diagonal":
        lo, hi = max(xs.min(), ys.min()), min(xs.max(), ys.max())
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    ax.legend(handles=[Patch(color="tab:blue", label="stable"), Patch(color="tab:orange", label="unstable"),
                       Patch(color="0.85", label="no cycle")], fontsize=7, loc="best")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


_BASIN_COLORS = {"gait": "tab:blue", "other_gait": "tab:green", "fell": "tab:red",
                 "invalid": "tab:purple", "no_impact": "tab:brown", "failed": "k", "undecided": "0.8",
                 "interrupted": "white"}


def plot_basin(basin, *, ax=None, by_reason=True):
    """Class map of a :class:`~hybridgait.analysis.Basin`; falls split by reason."""
    if ax is None:
        _, ax = plt.subplots()
    keys = []
    lab = basin.labels.copy().astype(object)
    if by_reason:
        for idx in np.ndindex(lab.shape):
            if lab[idx] in ("fell", "invalid", "other_gait"):
                lab[idx] = f"{lab[idx]}: {basin.reasons[idx]}"
    keys = sorted(set(lab.ravel()), key=lambda k: (k.split(":")[0] != "gait", k))
    palette = plt.get_cmap("tab10")
    colors = []
    for n, k in enumerate(keys):
        base = k.split(":")[0]
        colors.append(_BASIN_COLORS[base] if k == base else palette((n + 3) % 10))
    Z = np.vectorize(keys.index)(lab).astype(float)
    ax.pcolormesh(basin.x, basin.y, Z, cmap=ListedColormap(colors), vmin=-0.5,
                  vmax=len(keys) - 0.5, shading="nearest")
    z_star = basin.cycle.state if basin.cycle is not None else None
    if z_star is not None:
        ax.plot(basin.x[len(basin.x) // 2], basin.y[len(basin.y) // 2], "w*", ms=9, mec="k")
    ax.legend(handles=[Patch(color=c, label=k) for k, c in zip(keys, colors)], fontsize=6, loc="best")
    ax.set_xlabel(basin.axes[0])
    ax.set_ylabel(basin.axes[1])
    return ax
