"""A compass gait with one heavier leg: step asymmetry and the stride's period doubling.

Run:  python examples/asymmetric_compass_gait.py
Writes examples/output/asymmetric_compass_gait.png: along a continuation in the mass
of leg 2 (leg 1 keeps Goswami et al.'s 5 kg), the duration and length of each leg's
step, the stride's multipliers (one passes -1: a period doubling of the stride, a
gait of two different strides), and stick figures of one stride of the loaded walker.
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.analysis import continue_cycles  # noqa: E402
from hybridgait.plotting import plot_snapshots  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"


def main():
    walker = hg.AsymmetricCompassGait()  # both legs as Goswami et al.'s: 5 kg at 0.5 m, 3 degrees
    branch = continue_cycles(walker, "m2", start=hg.find_limit_cycle(walker), stop=6.0, step=0.02,
                             max_step=0.02, progress=False)
    print(branch)
    m2 = np.array(branch.values)
    steps = [walker.with_params(m2=v).stride_steps(c) for v, c in zip(m2, branch.cycles)]
    times = np.array([s.step_times for s in steps])
    lengths = np.array([s.step_lengths for s in steps])
    radius = np.array([c.spectral_radius for c in branch.cycles])
    pd = [b for b in branch.bifurcations if b.kind == "period_doubling"]
    for b in branch.bifurcations:
        print(f"  {b.kind} at m2 = {b.value:.6f} kg")

    fig = plt.figure(figsize=(12, 7))
    ax1 = fig.add_subplot(2, 2, 1)
    ax1.plot(m2, times[:, 0], label="leg 1 in stance")
    ax1.plot(m2, times[:, 1], label="leg 2 in stance")
    ax1.set_xlabel("mass of leg 2 (kg)")
    ax1.set_ylabel("step time (s)")
    ax1b = ax1.twinx()
    ax1b.plot(m2, lengths[:, 0], "--", color="C0")
    ax1b.plot(m2, lengths[:, 1], "--", color="C1")
    ax1b.set_ylabel("step length (m), dashed")
    ax1.legend(loc="upper left")
    ax2 = fig.add_subplot(2, 2, 2)
    ax2.plot(m2, radius, color="k")
    ax2.axhline(1.0, color="0.6", lw=0.8)
    for b in pd:
        ax2.axvline(b.value, color="C3", lw=0.8, label=f"period doubling, m2 = {b.value:.4f} kg")
    ax2.set_xlabel("mass of leg 2 (kg)")
    ax2.set_ylabel("spectral radius of the stride map")
    if pd:
        ax2.legend()
    ax3 = fig.add_subplot(2, 1, 2)
    loaded = walker.with_params(m2=5.2)
    cycle = hg.find_limit_cycle(loaded)
    traj = hg.simulate(loaded, cycle.state, steps=1, max_step=0.01)
    plot_snapshots(loaded, traj, n=14, ax=ax3)
    s = loaded.stride_steps(cycle)
    ax3.set_title(f"one stride at m2 = 5.2 kg: steps of {s.step_times[0]:.3f} s / {s.step_lengths[0]:.3f} m "
                  f"(leg 1 in stance) and {s.step_times[1]:.3f} s / {s.step_lengths[1]:.3f} m (leg 2)",
                  fontsize=9)
    fig.suptitle("Asymmetric compass gait: leg 1 of 5 kg, leg 2 loaded, 3 degree slope")
    fig.tight_layout()
    OUT.mkdir(exist_ok=True)
    path = OUT / "asymmetric_compass_gait.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return branch


if __name__ == "__main__":
    main()
