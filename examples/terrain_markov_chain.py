"""Falls of the compass gait on random ramps: the Markov chain of Byl and Tedrake against Monte Carlo.

Every step of the compass gait of Goswami et al. (1996) lands on one of seven ramps
(``DiscreteSlopes.gaussian(sigma, 7)``: equal-probability bins of a normal slope
distribution around 3 degrees).  ``markov_mfpt`` builds the Markov chain of Byl and
Tedrake (2009) on the mesh that follows the reachable set and gives the mean
first-passage time (steps before a fall) from one sparse solve; Monte Carlo on the same
ramps (``first_passage(..., terrain=...)``) checks it.  The figure compares a uniform
mesh with the default goal-oriented refinement (ten rounds from radius 0.5) and with
four more rounds: the uniform mesh falls short of Monte Carlo, more so the rarer the
falls; the refined chain reaches it, and its ``history`` shows whether the MFPT has
stopped changing.  Check that before quoting a number.
Writes examples/output/terrain_markov_chain.png.  [slow-example] About 10 min with the
``fast`` extra (numba); without it, coarser meshes and fewer walkers, about 30 min.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import DiscreteSlopes, first_passage, markov_mfpt  # noqa: E402

OUT = Path(__file__).resolve().parent / "output" / "terrain_markov_chain.png"
SIGMAS_DEG = [0.15, 0.2, 0.3, 0.4]


def main():
    model = hg.CompassGait()
    cycle = hg.find_limit_cycle(model)
    backend = "fast" if fast.available() else "scipy"
    if backend == "fast":
        chains = {"uniform, radius 0.2": dict(radius=0.2, refine=0),
                  "refined (default: radius 0.5, 10 rounds)": {},
                  "refined, 14 rounds": dict(refine=14)}
        walkers = 200
    else:
        print("numba not installed: coarser meshes and 40 walkers on the scipy path, about 30 min",
              flush=True)
        chains = {"uniform, radius 0.5": dict(radius=0.5, refine=0),
                  "refined, radius 1, 6 rounds": dict(radius=1.0, refine=6)}
        walkers = 40
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    results = {c: [] for c in chains}
    mc = []
    for sd in SIGMAS_DEG:
        terrain = DiscreteSlopes.gaussian(np.radians(sd), 7)
        for label, kwargs in chains.items():
            r = markov_mfpt(model, cycle, terrain=terrain, backend=backend, **kwargs)
            results[label].append(r.mfpt)
            rounds = ", ".join(f"{h.mfpt:.4g}" for h in r.history[-3:])
            print(f"sigma {sd:.2f} deg, {label}: MFPT {r.mfpt:.4g} steps "
                  f"(metastable {r.metastable_mfpt:.4g}; {r.mesh_size} points; last rounds {rounds})",
                  flush=True)
        expected = results[label][-1]  # inf if no sequence of ramps makes it fall
        max_steps = int(40 * max(expected, 10)) if np.isfinite(expected) else 100_000
        fp = first_passage(model, cycle, terrain=terrain, walkers=walkers, max_steps=max_steps,
                           seed=1, backend=backend)
        lo, hi = fp.mfpt_interval()
        mc.append((fp.mfpt, lo, hi))
        print(f"sigma {sd:.2f} deg, Monte Carlo: {fp.mfpt:.4g} steps (95 % {lo:.4g} .. {hi:.4g}, "
              f"{fp.failures}/{fp.walkers} fell)", flush=True)
    m, lo, hi = map(np.array, zip(*mc))
    ax.errorbar(SIGMAS_DEG, m, yerr=[m - lo, hi - m], fmt="k^", capsize=3, zorder=3,
                label=f"Monte Carlo ({walkers} walks), 95 %")
    for (label, values), style in zip(results.items(), ("s--", "o-", "d:")):
        ax.semilogy(SIGMAS_DEG, values, style, ms=4, label=f"chain, {label}")
    ax.set(xlabel="slope standard deviation (deg)", ylabel="mean first-passage time (steps)",
           yscale="log", title="Compass gait on 7 ramps around 3 deg")
    ax.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    print(f"wrote {OUT} ({backend} backend)")


if __name__ == "__main__":
    main()
