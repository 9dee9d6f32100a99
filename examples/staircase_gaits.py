"""The compass gait walking down (and up) a staircase.

Every footfall of the compass gait of Goswami et al. (1996) lands ``h`` above the
extension of its 3-degree tread (negative: a step down), the self-consistent staircase
whose treads are as long as the steps.  Continuing the staircase gait in ``h`` from the
slope's gait (``h = 0``) shows what steps down do: longer, faster steps, and a period
doubling (a multiplier through -1) near ``h = -1 cm``, as on a steeper slope; steps up
shorten the step until the branch ends in a fold near ``h = 1.33 cm``.  Also the same study on
level treads, where only the steps power the walk.  Writes
examples/output/staircase_gaits.png.  A few seconds.
"""
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import staircase_gaits  # noqa: E402

OUT = Path(__file__).resolve().parent / "output" / "staircase_gaits.png"


def branch(model, heights, start=None):
    gaits = staircase_gaits(model, heights, start=start)
    ok = [g for g in gaits if g.success]
    return (np.array([g.height for g in ok]), np.array([g.step_length for g in ok]),
            np.array([g.step_time for g in ok]), np.array([g.spectral_radius for g in ok]), gaits)


def main():
    model = hg.CompassGait()  # 3-degree treads
    down = branch(model, np.linspace(0.0, -0.03, 31))
    up = branch(model, np.linspace(0.0, 0.016, 17))
    # Level treads: start from the gait of a slope with about the same descent per step.
    level = model.with_params(gamma=0.0)
    steep = model.with_params(gamma=math.asin(0.005 / 0.5))
    start = steep.on_ramp(hg.find_limit_cycle(steep).state, -steep.gamma)
    flat = branch(level, np.linspace(-0.005, -0.03, 26), start=start)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    for (h, L, T, rho, _), label, style in ((down, "3 deg treads", "C0-"), (up, None, "C0-"),
                                            (flat, "level treads", "C1-")):
        ax1.plot(100 * h, L / T, style, label=label)
        ax2.plot(100 * h, rho, style, label=label)
    ax2.axhline(1.0, color="k", lw=0.8, ls=":")
    ax1.set(xlabel="floor step h (cm, negative down)", ylabel="speed (m/s)",
            title="Compass gait on a staircase")
    ax2.set(xlabel="floor step h (cm, negative down)", ylabel="spectral radius",
            title="stable below 1")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    for name, (h, L, T, rho, gaits) in (("3 deg treads, down", down), ("3 deg treads, up", up),
                                        ("level treads", flat)):
        unstable = h[rho >= 1]
        lost = next((g for g in gaits if not g.success), None)
        print(f"{name}: {h.size} gaits from h = {100 * h[0]:.2f} to {100 * h[-1]:.2f} cm; "
              + (f"unstable from h = {100 * unstable[0]:.2f} cm" if unstable.size else "all stable")
              + (f"; none at h = {100 * lost.height:.2f} cm ({lost.status})" if lost else ""))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
