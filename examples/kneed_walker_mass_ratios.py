"""Kneed walker, Roa et al. (2007) Figures 8 and 9: the mass ratios.

Figure 8: step time, step length and speed of the period-1 gait against
``mu = mc/m1`` for several slopes (a 2-D sweep continued from neighbours; stable
points solid, unstable open).  Figure 9: phase planes of the stable cycle as
``mu1 = m2/m1`` changes (three links) and as ``mu2 = m3/m1`` changes (stance leg).
With eq. (5) ``mu1 + mu2 = 1``, so the two are one change seen from both sides.
Writes examples/output/kneed_walker_fig8.png and kneed_walker_fig9.png.
Needs the ``analysis`` extra (pandas: the sweeps' tables).
[slow-example]
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import KneedPhysical, set_params, sweep  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
SLOPES = [0.05, 0.06, 0.07, 0.08, 0.09]


def figure8(model):
    table = sweep(model, {"gamma": SLOPES, "mu": np.linspace(0.5, 9.0, 35)}, progress=False)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for gamma, col in zip(SLOPES, plt.get_cmap("viridis")(np.linspace(0, 0.9, len(SLOPES)))):
        t = table[table.gamma == gamma]
        for ax, m in zip(axes, ("step_time", "step_length", "speed")):
            ax.plot(t.mu, t[m], color=col, lw=0.8, label=f"gamma = {gamma}")
            s = t[t.stable]
            ax.plot(s.mu, s[m], "o", color=col, ms=3)
            u = t[t.exists & ~t.stable]
            ax.plot(u.mu, u[m], "o", mfc="none", color=col, ms=3)
            ax.set_xlabel("mu = mc / m1")
            ax.set_ylabel(m.replace("_", " "))
    axes[0].legend(fontsize=7)
    fig.suptitle("Kneed walker: influence of mu (filled: stable, open: unstable; normalized units)", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "kneed_walker_fig8.png", dpi=130)
    st = table[table.stable]
    print(f"Figure 8: stable period-1 gaits for mu in [{st.mu.min():.2f}, {st.mu.max():.2f}] "
          f"over the slopes {SLOPES}; {int((~table.exists).sum())} of {len(table)} points without a cycle")
    print(f"wrote {OUT / 'kneed_walker_fig8.png'}")


def cycle_at(model, setter, values, guess):
    m = set_params(model, values, setter)
    return m, hg.find_limit_cycle(m, guess)


def figure9(model):
    setter = KneedPhysical()
    fig, axes = plt.subplots(2, 3, figsize=(12, 7))
    base = hg.find_limit_cycle(model)
    cmap = plt.get_cmap("plasma")
    # Continue from the example (mu1 = 0.7) outward: each cycle seeds its neighbour.
    runs = {"mu1": [0.7, 0.75, 0.8, 0.65, 0.6, 0.55], "mu2": [0.3, 0.25, 0.2, 0.35, 0.4, 0.45]}
    for row, (label, vals) in enumerate(runs.items()):
        guess, prev = base.state, None
        for i, v in enumerate(vals):
            if prev is not None and (v - vals[0]) * (prev - vals[0]) < 0:
                guess = base.state  # second direction starts from the example again
            frac = v if label == "mu1" else 1 - v
            m, c = cycle_at(model, setter, {"m2_fraction": frac}, guess)
            prev = v
            if not c.success:
                print(f"Figure 9: no cycle at {label} = {v}: {c.message}")
                continue
            guess = c.state
            tr = hg.simulate(m, c.state, steps=1, max_step=0.02)
            col = cmap(0.85 * i / (len(vals) - 1))
            links = range(3) if row == 0 else range(1)
            for k in links:
                axes[row, k].plot(tr.x[:, k], tr.x[:, k + 3], color=col, lw=1,
                                  ls="-" if c.stable else "--",
                                  label=f"{label} = {v:.2f}{'' if c.stable else ' (unstable)'}")
                axes[row, k].set_xlabel(f"{m.state_names[k]} (rad)")
                axes[row, k].set_ylabel(f"{m.state_names[k + 3]} (rad per sqrt(a1/g))")
    axes[0, 0].legend(fontsize=7)
    for k, name in enumerate(("stance leg", "thigh", "shank")):
        axes[0, k].set_title(f"{name}: influence of mu1", fontsize=9)
    axes[1, 0].set_title("stance leg: influence of mu2", fontsize=9)
    axes[1, 0].legend(fontsize=7)
    axes[1, 1].axis("off")
    axes[1, 2].axis("off")
    fig.tight_layout()
    fig.savefig(OUT / "kneed_walker_fig9.png", dpi=130)
    print(f"wrote {OUT / 'kneed_walker_fig9.png'}")


def main():
    OUT.mkdir(exist_ok=True)
    model = hg.KneedWalker()
    figure8(model)
    figure9(model)


if __name__ == "__main__":
    main()
