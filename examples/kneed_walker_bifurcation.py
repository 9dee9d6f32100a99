"""Kneed walker, Roa et al. (2007) Figure 7: step time, step length and speed against
the slope, with periods 1, 2, 4, 8 and then chaos.

The brute-force attractor (grey dots) is drawn with the continued branches (solid
stable, dashed unstable), the fold where the stable gait is born (square) and the
period doublings (circles).  The paper's example walker (Yamakita & Asano 2001),
normalized units (lengths in a1, time in sqrt(a1/g)).
Writes examples/output/kneed_walker_fig7.png and prints the bifurcation slopes.
With the ``fast`` extra (numba) about 40 s for 400 slopes; without it, 120 slopes on
the scipy path take several minutes.
[slow-example]
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import bifurcation_diagram, continue_cycles, switch_branch  # noqa: E402
from hybridgait.plotting import plot_branch, plot_diagram  # noqa: E402

OUT = Path(__file__).resolve().parent / "output" / "kneed_walker_fig7.png"
LOW, STOP = 0.03, 0.125


def brute_force_backend():
    """The compiled backend makes the continued branches (maps with their variational
    equations) and the 400-slope diagram take seconds instead of minutes."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return "scipy", 120
    return "fast", 400


def main():
    model = hg.KneedWalker()
    backend, n = brute_force_backend()
    if backend == "scipy":
        print("numba not installed: the scipy path with 120 slopes takes several minutes "
              "(pip install -e '.[fast]' for the compiled one)", flush=True)
    cycle = hg.find_limit_cycle(model, backend=backend)
    # Downward: the stable branch folds (det(J - I) = 0) and returns as the unstable
    # short-period gait; upward: period doublings.
    down = continue_cycles(model, "gamma", start=cycle, stop=LOW, step=2e-3, max_points=120,
                           backend=backend)
    brs = [continue_cycles(model, "gamma", start=cycle, stop=STOP, step=2e-3, backend=backend)]
    for _ in range(3):
        pds = [b for b in brs[-1].bifurcations if b.kind == "period_doubling"]
        if not pds:
            break
        brs.append(switch_branch(model, "gamma", pds[0], stop=STOP, backend=backend))
    for br in [down] + brs:
        for b in br.bifurcations:
            print(f"period {br.period}: {b.kind} at gamma = {b.value:.7f} rad "
                  f"({np.degrees(b.value):.4f} deg)")
    values = np.linspace(0.045, STOP, n)
    diag = bifurcation_diagram(model, "gamma", values, x0=cycle.state, transient=300, record=64,
                               backend=backend)
    print("brute force periods:", " ".join(f"{v:.4f}:{p}" for v, p in zip(values[::6], diag.period[::6])))
    if diag.falls.size:
        print(f"brute force: first fall at gamma = {diag.falls.min():.5f}")
    fig, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
    colors = ["k", "tab:blue", "tab:green", "tab:orange"]
    for ax, measure in zip(axes, ("step_time", "step_length", "speed")):
        plot_diagram(diag, measure, ax=ax)
        plot_branch(down, measure, ax=ax, color="k")
        for br, col in zip(brs, colors):
            plot_branch(br, measure, ax=ax, color=col, label=f"period {br.period}")
        ax.set_xlim(0.04, STOP)
    axes[0].legend(fontsize=7)
    axes[0].set_title("Kneed walker (Roa et al. 2007, Fig. 7): continued branches over the\n"
                      "brute-force attractor; square = fold, o = period doubling", fontsize=9)
    axes[-1].set_xlabel("slope gamma (rad)")
    fig.tight_layout()
    OUT.parent.mkdir(exist_ok=True)
    fig.savefig(OUT, dpi=130)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
