"""Falls of the compass gait on random ramps: the Markov chain of Byl and Tedrake against Monte Carlo.

Every step of the compass gait of Goswami et al. (1996) lands on one of seven ramps
(``DiscreteSlopes.gaussian(sigma, 7)``: equal-probability bins of a normal slope
distribution around 3 degrees).  ``markov_mfpt`` builds the Markov chain of Byl and
Tedrake (2009) on the mesh that follows the reachable set and gives the mean
first-passage time (steps before a fall) from one sparse solve; Monte Carlo on the same
ramps (``first_passage(..., terrain=...)``) checks it.  The figure shows the chain's
convergence in the mesh radius (barycentric interpolation rises towards Monte Carlo
from below as the radius shrinks; the nearest-point chain is closer at equal cost),
and that rarer falls need finer meshes: check the radius before quoting a number.
Writes examples/output/terrain_markov_chain.png.  [slow-example] About 3 min with the
``fast`` extra (numba); without it, a coarser mesh and fewer walkers, about 30 min.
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
        chains = [(0.3, "barycentric"), (0.2, "barycentric"), (0.2, "nearest")]
        walkers = 200
    else:
        print("numba not installed: coarser meshes and 40 walkers on the scipy path, about 30 min",
              flush=True)
        chains, walkers = [(0.6, "barycentric"), (0.4, "barycentric"), (0.4, "nearest")], 40
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    results = {c: [] for c in chains}
    mc = []
    for sd in SIGMAS_DEG:
        terrain = DiscreteSlopes.gaussian(np.radians(sd), 7)
        for radius, interp in chains:
            r = markov_mfpt(model, cycle, terrain=terrain, radius=radius, interpolation=interp,
                            backend=backend)
            results[(radius, interp)].append(r.mfpt)
            print(f"sigma {sd:.2f} deg, {interp} radius {radius}: MFPT {r.mfpt:.4g} steps "
                  f"(metastable {r.metastable_mfpt:.4g}; {r.mesh_size} points)", flush=True)
        expected = results[chains[-1]][-1]  # inf if no sequence of ramps makes it fall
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
    for (radius, interp), values in results.items():
        ax.semilogy(SIGMAS_DEG, values, "o-" if interp == "barycentric" else "s--", ms=4,
                    label=f"chain, {interp}, radius {radius} sd")
    ax.set(xlabel="slope standard deviation (deg)", ylabel="mean first-passage time (steps)",
           yscale="log", title="Compass gait on 7 ramps around 3 deg")
    ax.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    print(f"wrote {OUT} ({backend} backend)")


if __name__ == "__main__":
    main()
