"""Plotting of results (the only sub-package that imports matplotlib).

Every function takes an optional ``ax`` (or ``axes``) and returns the axes it
drew on, so figures compose; result objects' ``.plot()`` methods delegate here.
"""
from .geometry import plot_geometry  # noqa: F401
from .trajectory import plot_phase_portrait, plot_snapshots, plot_trajectory  # noqa: F401
from .bifurcation import (plot_basin, plot_bifurcations, plot_branch, plot_diagram,  # noqa: F401
                          plot_multipliers, plot_stability_map)
from .animation import animate, inline, save_animation  # noqa: F401
from .cycle import plot_cycle, plot_multipliers_circle  # noqa: F401
from .energy import plot_energy_budget  # noqa: F401
