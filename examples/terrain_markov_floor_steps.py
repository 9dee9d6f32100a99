"""Falls of the kneed walker on random floor steps: the Markov chain against Monte Carlo.

Every footfall of the kneed walker (the seed paper's example, gamma = 0.05, normalized
units) lands on one of five levels above or below the ramp's extension
(``DiscreteHeights.gaussian(sigma, 5)``: equal-probability bins of a normal
distribution of floor heights, in thigh lengths ``a1``).  After such a footfall the
trailing foot is on the old level, so the post-impact state is off the slope's
Poincaré section: the chain of ``markov_mfpt`` keeps the section's coordinates and
lifts them onto each floor step's own section
(``model.hybrid_on_ground(level).section``).  Monte Carlo on the same floor steps
(``first_passage(..., terrain=...)``) checks it.  The figure compares the uniform base
mesh (radius 0.5) with the default goal-oriented refinement (ten rounds): the base
mesh falls short, the refined chain reaches Monte Carlo; check ``history`` before
quoting a number.
Writes examples/output/terrain_markov_floor_steps.png.  [slow-example] About 1.5 min with
the ``fast`` extra (numba); without it, a coarser mesh and fewer walkers, about 20 min.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import DiscreteHeights, first_passage, markov_mfpt  # noqa: E402

OUT = Path(__file__).resolve().parent / "output" / "terrain_markov_floor_steps.png"
SIGMAS = [0.0025, 0.003, 0.004, 0.005]  # floor-height standard deviations, a1


def main():
    model = hg.KneedWalker()
    cycle = hg.find_limit_cycle(model)
    backend = "fast" if fast.available() else "scipy"
    if backend == "fast":
        chains = {"uniform, radius 0.5": dict(refine=0), "refined (default: 10 rounds)": {}}
        walkers = 2000
    else:
        print("numba not installed: a coarser mesh and 200 walkers on the scipy path", flush=True)
        chains = {"uniform, radius 1": dict(radius=1.0, refine=0),
                  "refined, radius 1, 6 rounds": dict(radius=1.0, refine=6)}
        walkers = 200
    results = {c: [] for c in chains}
    mc = []
    for sd in SIGMAS:
        terrain = DiscreteHeights.gaussian(sd, 5)
        for label, kwargs in chains.items():
            r = markov_mfpt(model, cycle, terrain=terrain, backend=backend, **kwargs)
            results[label].append(r.mfpt)
            rounds = ", ".join(f"{h.mfpt:.4g}" for h in r.history[-3:])
            print(f"sigma {sd:g} a1, {label}: MFPT {r.mfpt:.4g} steps (metastable "
                  f"{r.metastable_mfpt:.4g}; {r.mesh_size} points; last rounds {rounds}; "
                  f"leave_share {r.leave_share:.2g})", flush=True)
        expected = results[label][-1]
        max_steps = int(40 * max(expected, 10)) if np.isfinite(expected) else 100_000
        fp = first_passage(model, cycle, terrain=terrain, walkers=walkers, max_steps=max_steps,
                           seed=1, backend=backend)
        lo, hi = fp.mfpt_interval()
        mc.append((fp.mfpt, lo, hi))
        print(f"sigma {sd:g} a1, Monte Carlo: {fp.mfpt:.4g} steps (95 % {lo:.4g} .. {hi:.4g}, "
              f"{fp.failures}/{fp.walkers} fell)", flush=True)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    m, lo, hi = map(np.array, zip(*mc))
    ax.errorbar(SIGMAS, m, yerr=[m - lo, hi - m], fmt="k^", capsize=3, zorder=3,
                label=f"Monte Carlo ({walkers} walks), 95 %")
    for (label, values), style in zip(results.items(), ("s--", "o-")):
        ax.plot(SIGMAS, values, style, ms=4, label=f"chain, {label}")
    ax.set(xlabel="floor-height standard deviation (a1)", ylabel="mean first-passage time (steps)",
           yscale="log", title="Kneed walker (gamma = 0.05) on 5 floor steps")
    ax.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    print(f"wrote {OUT} ({backend} backend)")


if __name__ == "__main__":
    main()
