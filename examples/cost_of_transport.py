"""Energy budgets of gaits: where the kneed walker loses its energy, and what the
7-link biped's controller pays per metre.  [slow-example]

1. Passive kneed walker (Roa et al. 2007, segmented stance leg), period-one gaits from
   gamma = 0.05 up to 0.09: the slope pays for the impacts, so the cost of transport is
   ``sin(gamma)`` (checked), and the budget splits the loss between the knee strike
   and the heel strike.
2. The 7-link biped under the twisting controller (exact model, nominal settings)
   at several commanded step lengths: the positive work of the joint torques per
   unit weight and distance (the specific mechanical cost of transport ``c_mt`` of
   Collins et al. 2005), and the net work, which on a gait equals the impact's loss.

Run: ``python examples/cost_of_transport.py`` (about 20 s with numba installed;
the biped's cycles run on the compiled closed loop when it is available, ``--scipy``
forces the reference path); writes ``examples/output/cost_of_transport.png`` and
``.json``.
"""
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import continue_cycles, energy_budget  # noqa: E402
from hybridgait.control import TwistingWalkingController  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
BACKEND = "fast" if fast.available() and "--scipy" not in sys.argv else "scipy"
STEP_LENGTHS = (0.08, 0.10, 0.12, 0.14, 0.15, 0.16)  # m, commanded


def kneed_budgets():
    """Budgets along the kneed walker's period-one branch, from the paper's example
    (gamma = 0.05) up to 0.09."""
    walker = hg.KneedWalker()
    start = hg.find_limit_cycle(walker)
    branch = continue_cycles(walker, "gamma", start=start, stop=0.09, method="natural", step=0.004,
                             max_step=0.004, detect=False)
    rows = []
    for value, cycle in zip(branch.values, branch.cycles):
        b = energy_budget(cycle)
        knee = sum(loss for loss, kind in zip(b.impact_losses, b.impact_kinds) if kind == "knee_strike")
        rows.append(dict(gamma=float(value), cost_of_transport=b.cost_of_transport,
                         sin_gamma=math.sin(value), impact_loss=b.impact_loss,
                         knee_share=knee / b.impact_loss, stable=bool(cycle.stable)))
    return rows


def biped_budgets():
    robot = hg.Biped7()
    rows = []
    for s in STEP_LENGTHS:
        ctrl = TwistingWalkingController(robot, step_length=s)
        x = ctrl.start_state()
        for _ in range(3):  # walk in from the rest pose, then Newton
            r = hg.step_map(robot, x, controller=ctrl, backend=BACKEND)
            if not r.success:
                break
            x = r.state
        cycle = hg.find_limit_cycle(robot, x, controller=ctrl, backend=BACKEND)
        if not cycle.success:
            print(f"step length {s}: no gait ({cycle.message})")
            rows.append(dict(step_length=s, success=False, message=cycle.message))
            continue
        b = energy_budget(cycle, controller=ctrl, backend=BACKEND)
        rows.append(dict(step_length=s, success=True, step_time=cycle.step_time, speed=cycle.speed,
                         cost_of_transport=b.cost_of_transport, positive_work=b.actuator_positive_work,
                         net_work=b.actuator_work, impact_loss=b.impact_loss,
                         relative_residual=b.relative_residual))
    return rows


def main():
    OUT.mkdir(exist_ok=True)
    kneed = kneed_budgets()
    for r in kneed:
        assert abs(r["cost_of_transport"] - r["sin_gamma"]) < 1e-7, r
        print(f"kneed gamma {r['gamma']:.3f}: cost of transport {r['cost_of_transport']:.6f} "
              f"(sin gamma {r['sin_gamma']:.6f}), knee strike {100 * r['knee_share']:.2f} % of the loss")
    biped = biped_budgets()
    for r in biped:
        if r["success"]:
            print(f"biped step {r['step_length']:.3f} m: speed {r['speed']:.3f} m/s, c_mt "
                  f"{r['cost_of_transport']:.4f}, net work {r['net_work']:.5f} J = impact loss "
                  f"{r['impact_loss']:.5f} J (residual {r['relative_residual']:.1e})")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    g = [r["gamma"] for r in kneed]
    a1.plot(g, [100 * r["knee_share"] for r in kneed], "o-")
    a1.set_xlabel("slope gamma (rad)")
    a1.set_ylabel("knee strike's share of the loss (%)")
    a1.set_title("kneed walker: the slope pays sin(gamma)")
    ok = [r for r in biped if r["success"]]
    a2.plot([r["step_length"] for r in ok], [r["cost_of_transport"] for r in ok], "s-")
    a2.set_xlabel("commanded step length (m)")
    a2.set_ylabel("c_mt (positive joint work / (M g d))")
    a2.set_title("7-link biped, twisting controller")
    fig.tight_layout()
    fig.savefig(OUT / "cost_of_transport.png", dpi=100)
    (OUT / "cost_of_transport.json").write_text(json.dumps(dict(kneed=kneed, biped=biped, backend=BACKEND),
                                                           indent=1))
    print(f"wrote {OUT / 'cost_of_transport.png'} and .json")


if __name__ == "__main__":
    main()
