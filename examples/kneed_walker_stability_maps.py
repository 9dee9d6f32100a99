"""Kneed walker: stability maps testing the empirical claims (9) and (10) of Roa et al. (2007).

Claims: stable cycles need ``mc > m2 + m3`` (``mu > 1``) and ``m2 >= m3``
(``mu1 >= mu2``), eq. (9); ``a2 >= b2`` (``beta1 >= beta2``) and ``a3 >= b3``, eq. (10).
Each map sweeps the slope against one study variable of the paper's example walker
(:class:`hybridgait.analysis.KneedPhysical`: the leg mass and link lengths held fixed),
continuing from neighbours; blue stable, orange unstable, grey no period-1 cycle found.
The dashed line is the claim's boundary.  Prints, per claim, the fraction of stable
points on each side of the boundary.
Writes examples/output/kneed_walker_claims.png and kneed_walker_claims.csv, and the
sweeps' resumable results files ``claims_*.jsonl`` (a rerun reuses them; delete them
to recompute).  Needs the ``analysis`` extra (pandas: the sweeps' tables).
[slow-example]
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import KneedPhysical, sweep  # noqa: E402
from hybridgait.plotting import plot_stability_map  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
SLOPES = np.linspace(0.045, 0.105, 9)
CLAIMS = [("mu", np.linspace(0.25, 4.0, 16), 1.0, "(9) mc > m2 + m3: mu > 1"),
          ("m2_fraction", np.linspace(0.2, 0.85, 14), 0.5, "(9) m2 >= m3: mu1 >= mu2"),
          ("thigh_com", np.linspace(0.05, 0.9, 18), 0.5, "(10) a2 >= b2 (beta1 >= beta2)"),
          ("shank_com", np.linspace(0.1, 0.9, 17), 0.5, "(10) a3 >= b3")]


def main():
    OUT.mkdir(exist_ok=True)
    model = hg.KneedWalker()
    setter = KneedPhysical()
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    frames = []
    for ax, (name, values, edge, title) in zip(axes.ravel(), CLAIMS):
        t = sweep(model, {"gamma": SLOPES, name: values}, setter=setter, progress=False,
                  results_file=OUT / f"claims_{name}.jsonl")
        plot_stability_map(t, name, "gamma", ax=ax, title=title)
        ax.axvline(edge, color="k", ls="--", lw=0.8)
        ax.axvline(setter.base(model, name), color="w", ls=":", lw=1.0)
        # The boundary value itself satisfies the claim (>=); 1e-9 absorbs linspace rounding.
        above, below = t[t[name] >= edge - 1e-9], t[t[name] < edge - 1e-9]
        print(f"{title}: stable {int(above.stable.sum())}/{len(above)} where the claim holds, "
              f"{int(below.stable.sum())}/{len(below)} where it is violated"
              + (f" (violating stable points at {name} = "
                 f"{sorted(set(np.round(below[below.stable][name], 3)))})" if below.stable.any() else ""))
        frames.append(t.assign(study=name, value=t[name]).drop(columns=[name]))
    fig.suptitle("Kneed walker: stability of the period-1 gait (dotted: the paper's example)", fontsize=10)
    fig.tight_layout()
    fig.savefig(OUT / "kneed_walker_claims.png", dpi=130)
    import pandas as pd

    pd.concat(frames).to_csv(OUT / "kneed_walker_claims.csv", index=False)
    print(f"wrote {OUT / 'kneed_walker_claims.png'}")


if __name__ == "__main__":
    main()
