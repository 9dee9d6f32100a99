"""Figures written straight to files, head-less (used by the command line).

Each function saves to ``path`` (creating its folder) and closes the figure, so a
long-running process does not accumulate figures.  They draw with the process's
matplotlib backend and never show a window, so a notebook's backend is left alone;
the command line selects Agg (``MPLBACKEND``, unless set) so it needs no display.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["save_cycle_figure", "save_trajectory_figure", "save_trajectory_animation",
           "save_branch_figure", "save_sweep_figure"]


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, plt):
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)


def save_cycle_figure(cycle, path):
    """Phase portraits and multipliers of a limit cycle (``LimitCycle.plot``)."""
    plt = _pyplot()
    ax, _ = cycle.plot()
    _save(ax.figure, path, plt)


def save_trajectory_figure(traj, path, *, time_unit="s"):
    """Time series of a trajectory with its impacts marked."""
    plt = _pyplot()
    ax = traj.plot()
    ax.set_xlabel(f"time ({time_unit})")
    _save(ax.figure, path, plt)


def save_trajectory_animation(model, traj, path, *, fps=25, speed=1.0):
    """Stick-figure animation of a trajectory, GIF (Pillow) or MP4 (ffmpeg)."""
    _pyplot()
    from .animation import animate, save_animation

    save_animation(animate(model, traj, fps=fps, speed=speed), path, close=True)


def save_branch_figure(branch, path, *, measure="step_time"):
    """A continued branch (``measure`` against the parameter) beside its multipliers."""
    plt = _pyplot()
    from .bifurcation import plot_multipliers

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    branch.plot(measure, ax=axes[0])
    plot_multipliers(branch, ax=axes[1])
    fig.tight_layout()
    _save(fig, path, plt)


def save_sweep_figure(table, names, path):
    """A sweep table: a stability map for two parameters, step time against one."""
    plt = _pyplot()
    if len(names) == 2:
        from .bifurcation import plot_stability_map

        ax = plot_stability_map(table, names[0], names[1])
    else:
        _, ax = plt.subplots()
        for stable, style in ((True, "-"), (False, "--")):
            sel = table[table["exists"] & (table["stable"] == stable)]
            ax.plot(sel[names[0]], sel["step_time"], style, marker=".",
                    label="stable" if stable else "unstable")
        ax.set_xlabel(names[0])
        ax.set_ylabel("step time")
        ax.legend()
    _save(ax.figure, path, plt)
