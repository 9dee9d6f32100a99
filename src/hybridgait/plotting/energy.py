"""Energy budgets: the terms of the work-energy balance as bars."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["plot_energy_budget"]

_LABELS = {"gravity_work": "gravity", "actuator_positive_work": "joints +", "actuator_negative_work": "joints -",
           "external_work": "pushes", "impact_loss": "impacts (lost)", "kinetic_change": "dT",
           "residual": "residual"}


def plot_energy_budget(budget, *, ax=None, **kwargs):
    """Bars of an :class:`~hybridgait.analysis.EnergyBudget` (or of a sequence of them,
    one group per step, e.g. from :func:`~hybridgait.analysis.step_budgets`): work put
    in positive, the impacts' loss negative, in the budget's energy unit.  Returns the
    axes."""
    budgets = list(budget) if isinstance(budget, (list, tuple)) else [budget]
    if not budgets:
        raise ValueError("plot_energy_budget: no budget to plot")
    ax = ax or plt.subplots(figsize=(7, 3.5))[1]
    terms = type(budgets[0]).TERMS
    width = 0.8 / len(budgets)
    x = np.arange(len(terms))
    for k, b in enumerate(budgets):
        vals = [-b.impact_loss if n == "impact_loss" else getattr(b, n) for n in terms]
        ax.bar(x + (k - (len(budgets) - 1) / 2) * width, vals, width,
               label=f"step {k}" if len(budgets) > 1 else None, **kwargs)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels([_LABELS[n] for n in terms], rotation=20)
    ax.set_ylabel(f"energy ({budgets[0].energy_unit})")
    if len(budgets) > 1:
        ax.legend(fontsize="small", ncol=min(4, len(budgets)))
    return ax
