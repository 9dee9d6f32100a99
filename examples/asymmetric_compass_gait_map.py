"""Which prosthetic legs keep the compass gait's stride stable?  A map over leg 2's mass and mass location.

Run:  python examples/asymmetric_compass_gait_map.py
Leg 1 is Goswami et al.'s (5 kg at 0.5 m from the foot of a 1 m leg, 3 degree slope);
leg 2's mass ``m2`` and the distance ``a2`` of that mass from its foot are swept
(``hybridgait.analysis.sweep``, continuing from neighbours; the compiled backend when
numba is installed).  Left: stability of the period-one stride (blue stable, orange
unstable, grey none found).  Right: the step-time asymmetry ``(T1 - T2) / (T1 + T2)`` of
the stride (``AsymmetricCompassGait.stride_steps``), where a stride exists.
Writes examples/output/asymmetric_compass_gait_map.png and asymmetric_compass_gait_map.csv.
Needs the ``analysis`` extra (pandas: the sweep's table); with the ``fast`` extra
(numba) the sweep takes seconds.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import sweep  # noqa: E402
from hybridgait.plotting import plot_stability_map  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
M2 = np.linspace(3.0, 7.0, 21)   # kg
A2 = np.linspace(0.3, 0.7, 17)   # m from the foot


def main():
    OUT.mkdir(exist_ok=True)
    backend = "fast" if fast.available() else "scipy"
    walker = hg.AsymmetricCompassGait()
    table = sweep(walker, {"m2": M2, "a2": A2}, backend=backend, progress=False)
    asym = np.full(len(table), np.nan)
    names = list(walker.state_names)
    for k, (_, row) in enumerate(table.iterrows()):
        if row["exists"]:
            model = walker.with_params(m2=row["m2"], a2=row["a2"])
            stride = hg.step_map(model, row[names].to_numpy(float), backend=backend)
            if stride.success:
                asym[k] = model.stride_steps(stride).time_asymmetry
    table["time_asymmetry"] = asym
    n_stable = int(table["stable"].sum())
    print(f"{len(table)} legs, {int(table['exists'].sum())} with a stride, {n_stable} stable "
          f"({backend} backend)")
    stable = table[table["stable"]]
    if len(stable):
        print(f"  stable strides: m2 in [{stable.m2.min():.2f}, {stable.m2.max():.2f}] kg, "
              f"|time asymmetry| <= {np.nanmax(np.abs(stable.time_asymmetry)):.3f}")

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_stability_map(table, "m2", "a2", ax=ax1, title="period-one stride")
    ax1.plot([walker.m1], [walker.a1], "w*", ms=10)
    Z = np.full((A2.size, M2.size), np.nan)
    for _, r in table.iterrows():
        Z[np.searchsorted(A2, r["a2"]), np.searchsorted(M2, r["m2"])] = r["time_asymmetry"]
    lim = np.nanmax(np.abs(Z)) if np.isfinite(Z).any() else 1.0
    im = ax2.pcolormesh(M2, A2, Z, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
    fig.colorbar(im, ax=ax2, label="(T1 - T2) / (T1 + T2)")
    ax2.plot([walker.m1], [walker.a1], "k*", ms=10)
    ax2.set_xlabel("m2 (kg)")
    ax2.set_ylabel("a2 (m from the foot)")
    ax2.set_title("step-time asymmetry of the stride", fontsize=9)
    ax1.set_xlabel("m2 (kg)")
    ax1.set_ylabel("a2 (m from the foot)")
    fig.suptitle("Compass gait, leg 1 as Goswami et al.'s (star), leg 2 varied", fontsize=10)
    fig.tight_layout()
    fig.savefig(OUT / "asymmetric_compass_gait_map.png", dpi=120)
    table.to_csv(OUT / "asymmetric_compass_gait_map.csv", index=False)
    print(f"wrote {OUT / 'asymmetric_compass_gait_map.png'}")
    return table


if __name__ == "__main__":
    main()
