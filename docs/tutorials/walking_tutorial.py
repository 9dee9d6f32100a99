# ---
# jupyter:
#   jupytext:
#     formats: py:percent,ipynb
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Tutorial: from parameters to a bifurcation diagram
#
# This notebook walks through the whole pipeline of hybridgait on Garcia's simplest
# walker, then repeats the essential steps on the passive kneed walker of Roa et al.:
#
# model → `simulate` → `Trajectory` → `find_limit_cycle` → `LimitCycle` →
# `continue_cycles` → `Branch` → bifurcation diagram, with results saved to disk
# on the way.
#
# It is kept as a jupytext percent script: open it in Jupyter with jupytext, or make
# a notebook with `jupytext --to notebook docs/tutorials/walking_tutorial.py`.  The
# test suite runs it as a plain script (`python docs/tutorials/walking_tutorial.py`),
# which writes the figures shown on this page into `docs/tutorials/output/`.

# %%
from pathlib import Path

import matplotlib

if __name__ == "__main__":  # running as a script (tests, docs): no display
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import continue_cycles  # noqa: E402
from hybridgait.plotting import plot_branch, plot_phase_portrait  # noqa: E402

try:
    OUT = Path(__file__).resolve().parent / "output"
except NameError:  # in a notebook
    OUT = Path("output")
OUT.mkdir(exist_ok=True)

# %% [markdown]
# ## 1. A model is a frozen set of parameters
#
# The simplest walker has one parameter, the slope `gamma` (rad).  Lengths are in leg
# lengths `l` and time in `sqrt(l/g)`.  Changing a parameter gives a new model.

# %%
walker = hg.SimplestWalker(gamma=0.009)
print(walker, walker.state_names, walker.time_unit)
steeper = walker.with_params(gamma=0.012)

# %% [markdown]
# ## 2. The periodic gait and its stability
#
# `find_limit_cycle` solves for a fixed point of the step map on the Poincaré section
# just after heel strike; with no guess it starts from the model's documented
# default.  The result has names and units in its repr (and a table in Jupyter).
# The multipliers are the eigenvalues of the section map's Jacobian: all inside the
# unit circle means stable.

# %%
cycle = hg.find_limit_cycle(walker)
print(cycle)
print("Garcia's (theta, phi, dtheta, dphi):", hg.SimplestWalker.to_garcia(cycle.state))

# %% [markdown]
# ## 3. Walking: trajectories, impacts, plots
#
# `simulate` returns a `Trajectory`: samples in the model's state layout, the
# impacts, and a status (a fall is a status, not an exception).  Start slightly off
# the cycle and watch it converge.

# %%
traj = hg.simulate(walker, cycle.state + [0.0, 0.0, 0.002, 0.0], steps=6, max_step=0.05)
print(traj)
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
traj.plot(["th_st", "th_sw"], ax=axes[0])
axes[0].set_xlabel("time (sqrt(l/g))")
plot_phase_portrait(traj, "th_st", "dth_st", ax=axes[1], label="stance")
plot_phase_portrait(traj, "th_sw", "dth_sw", ax=axes[1], label="swing")
axes[1].legend()
fig.tight_layout()
fig.savefig(OUT / "tutorial_walk.png", dpi=90)

# %% [markdown]
# ![walk](output/tutorial_walk.png)
#
# In Jupyter, `hybridgait.plotting.inline(hg.plotting.animate(walker, traj))`
# shows an animation player; `traj.animate("walk.gif")` writes a GIF.
#
# Where did the energy go?  `energy_budget` closes the work-energy balance of any
# walk: kinetic energy lost at the impacts against the work of gravity (and of the
# joints and pushes, for the actuated biped).  On the gait the slope pays exactly for
# the impacts, so the cost of transport is `sin(gamma)`; the walk above started a
# little slower than the gait, and on its way back to it gravity gave more than the
# impacts took (its kinetic energy rose).

# %%
from hybridgait.analysis import energy_budget  # noqa: E402

print(energy_budget(cycle))
budget = energy_budget(traj)
print(f"walk: loss {budget.impact_loss:.6f}, gravity {budget.gravity_work:.6f}, "
      f"kinetic change {budget.kinetic_change:.2e}, residual {budget.residual:.1e} (units M g l)")

# %% [markdown]
# ## 4. Results on disk
#
# `hg.save` writes JSON (small objects) or NPZ (large ones); the model class and
# parameters are stored, so a loaded cycle knows its model.

# %%
path = hg.save(cycle, OUT / "simplest_cycle.json")
loaded = hg.load(path)
print(loaded.model, loaded.step_time == cycle.step_time)
path.unlink()

# %% [markdown]
# ## 5. Continuation in the slope, and a bifurcation diagram
#
# `continue_cycles` follows the gait as `gamma` grows (pseudo-arclength) and detects
# bifurcations by test functions on the multipliers.  Garcia et al. (1998) report
# the first period doubling near `gamma = 0.0151`.

# %%
branch = continue_cycles(walker, "gamma", start=cycle, stop=0.017, step=0.001)
print(branch)
for b in branch.bifurcations:
    print(b)
fig, ax = plt.subplots(figsize=(6, 4))
plot_branch(branch, "step_time", ax=ax)
ax.set_title("simplest walker: period-1 branch (dashed: unstable)")
fig.tight_layout()
fig.savefig(OUT / "tutorial_branch.png", dpi=90)

# %% [markdown]
# ![branch](output/tutorial_branch.png)
#
# A branch converts to a table with `branch.to_dataframe()` (pandas).

# %% [markdown]
# ## 6. The kneed walker: the same steps
#
# The passive kneed walker (normalized units: masses in `m1`, lengths in `a1`, time
# in `sqrt(a1/g)`) has two phases per step (knee unlocked, then locked after knee
# strike).  Everything above applies unchanged.

# %%
kneed = hg.KneedWalker(gamma=0.05)
kcycle = hg.find_limit_cycle(kneed)
print(kcycle)
kbranch = continue_cycles(kneed, "gamma", start=kcycle, stop=0.06, step=0.002, max_points=10)
print(kbranch)
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
ktraj = hg.simulate(kneed, kcycle.state, steps=1, max_step=0.02)
ktraj.plot(["th1", "th2", "th3"], ax=axes[0])
plot_branch(kbranch, "step_time", ax=axes[1])
fig.tight_layout()
fig.savefig(OUT / "tutorial_kneed.png", dpi=90)

# %% [markdown]
# ![kneed](output/tutorial_kneed.png)
#
# The long diagrams of the kneed walker paper (Figures 7-9) are examples in the
# [gallery](../gallery/index.md).

# %% [markdown]
# ## 7. Uneven ground: how long does the gait survive?
#
# Real ground is not a perfect slope.  `first_passage` walks many walkers on ramps
# whose slopes are drawn per step around the nominal one and counts the steps
# before each falls; `gait_sensitivity` linearizes the step-to-step map in the
# ramp's slope (the gait sensitivity norm of Hobbelen and Wisse 2007).  The
# simplest walker at this slope is fragile: a spread of a fifth of the slope
# brings it down in a few steps (see the [terrain page](../terrain.md)).  For
# falls too rare to count, `markov_mfpt` computes the mean first-passage time from
# the Markov chain of Byl and Tedrake on the reachable states
# (`examples/terrain_markov_chain.py` checks it against Monte Carlo on the compass
# gait up to about 8000 steps).

# %%
from hybridgait.analysis import first_passage, gait_sensitivity  # noqa: E402

gs = gait_sensitivity(walker, cycle)
print(gs)
fp = first_passage(walker, cycle, sigma=0.002, walkers=40, max_steps=200, seed=1)
print(fp)

# %% [markdown]
# ## 8. Floor steps and staircases
#
# Hobbelen and Wisse define their gait sensitivity norm with floor height
# variations: a footfall landing on ground above or below the ramp's extension.
# `walk_terrain(..., heights=...)` walks over them (vertical, in the model's length
# unit, negative down), `gait_sensitivity(..., disturbance="height")` linearizes in
# them, and `first_passage(..., height_sigma=...)` draws them at random.  The same
# step down at every footfall is a staircase whose treads are as long as the steps:
# `find_staircase_gait` finds its periodic gait (Newton on the full state: the feet
# land at different heights, so the gait is off the slope's section), and
# `staircase_gaits` continues it in the rise
# (`examples/staircase_gaits.py`: the compass gait period-doubles about 1 cm down).

# %%
from hybridgait.analysis import find_staircase_gait, walk_terrain  # noqa: E402

print(walk_terrain(walker, cycle, heights=[-0.001, 0.0, 0.0005, 0.0]))
print(gait_sensitivity(walker, cycle, disturbance="height"))
stairs = find_staircase_gait(walker, -0.0005)  # half a thousandth of a leg down per step
print(stairs, f"descent per step {stairs.descent:.5f} l")
