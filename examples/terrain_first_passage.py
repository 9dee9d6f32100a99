"""Mean first-passage time of the compass gait on random slopes.

Every step of the compass gait of Goswami et al. (1996) lands on a ramp of its own
slope, drawn from a normal distribution around 3 degrees (the stochastic terrain of
Byl and Tedrake 2009).  For several standard deviations, 120 walks of up to 400 steps
(30 on the scipy path) give the mean first-passage time (steps before a fall) with its 95 % interval, and
the Kaplan-Meier survival curves show the straight lines in log scale of a
metastable walker.  The gait sensitivity norm (Hobbelen and Wisse 2007) and the
linear prediction of the step-time spread come from the step-to-step linearization.
Writes examples/output/terrain_first_passage.png.  About 7 s with the ``fast`` extra
(numba); without it, 30 walks per slope spread on the scipy path take a few minutes.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import first_passage, gait_sensitivity  # noqa: E402

OUT = Path(__file__).resolve().parent / "output" / "terrain_first_passage.png"
SIGMAS = np.radians([0.1, 0.12, 0.15, 0.2, 0.25, 0.3, 0.4])


def main():
    model = hg.CompassGait()
    cycle = hg.find_limit_cycle(model)
    gs = gait_sensitivity(model, cycle)
    print(f"gait sensitivity norm (step time, step length): {gs.norm():.4g} per rad")
    floor = gait_sensitivity(model, cycle, disturbance="height")  # Hobbelen and Wisse's floor steps
    print(f"  and to floor height variations: {floor.norm():.4g} per m")
    backend = "fast" if fast.available() else "scipy"
    walkers = 120 if backend == "fast" else 30
    if backend == "scipy":
        print("numba not installed: 30 walks per spread on the scipy path, a few minutes", flush=True)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    mfpt, lo, hi = [], [], []
    for sigma in SIGMAS:
        fp = first_passage(model, cycle, sigma=float(sigma), walkers=walkers, max_steps=400,
                           seed=1, backend=backend)
        a, b = fp.mfpt_interval()
        mfpt.append(fp.mfpt), lo.append(a), hi.append(b)
        std = gs.stationary_std(float(sigma))["step_time"]
        print(f"sigma {np.degrees(sigma):.2f} deg: {fp.failures}/{fp.walkers} fell, "
              f"MFPT {fp.mfpt:.4g} steps (95 % {a:.4g} .. {b:.4g}); "
              f"linear step-time std {std:.3g} s")
        k, S = fp.survival()
        ax2.semilogy(k, np.maximum(S, 1e-3), label=f"{np.degrees(sigma):.2f} deg")
    mfpt, lo, hi = map(np.array, (mfpt, lo, hi))
    finite = np.isfinite(hi)
    ax1.errorbar(np.degrees(SIGMAS[finite]), mfpt[finite],
                 yerr=[mfpt[finite] - lo[finite], hi[finite] - mfpt[finite]], fmt="o-", capsize=3)
    ax1.plot(np.degrees(SIGMAS[~finite]), lo[~finite], "^", label="lower bound (no fall)")
    ax1.set(xlabel="slope standard deviation (deg)", ylabel="mean first-passage time (steps)",
            yscale="log", title="Compass gait, mean slope 3 deg")
    if not finite.all():
        ax1.legend(fontsize=8)
    ax2.set(xlabel="steps k", ylabel="P(k steps without a fall)", title="Kaplan-Meier survival")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    print(f"wrote {OUT} ({backend} backend)")


if __name__ == "__main__":
    main()
