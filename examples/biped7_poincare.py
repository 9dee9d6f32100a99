"""Closed-loop Poincare map of the 7-link biped: fixed point and multipliers, and how
they move with the gains and with alpha.  [slow-example]

The map goes from just after one touchdown to just after the next (the pinned impact
of the paper), on the 7 independent coordinates of ``Biped7.section()``.  The
Jacobian comes from the variational equations with saltation matrices, the law's
slope inside its smoothing layer entering exactly (``linearized_law``).

The scan (contact checks recorded, not enforced: ``check_contact=False``, each row
reports the CoP range along the cycle) scales both gain vectors of eq. (20), ``k1 = k2 = c * PAPER_GAINS``, and
varies ``alpha`` with the paper's gains; every other setting is the nominal one
(exact model, ``target_offset = 5 mm``).  Each cycle starts Newton from the fixed
point of the neighbouring parameter value (the rest pose, three steps in, for the
nominal one).

Run: ``python examples/biped7_poincare.py`` (the scan, 11 cycles; on the compiled
closed loop when numba is installed, ``--scipy`` for the reference path: 14 min of CPU;
writes ``examples/output/biped7_poincare.png`` and ``.json``),
``--quick`` (nominal cycle only), ``--accuracy`` (the multiplier accuracy study of
``docs/biped7.md``: integration tolerance, smoothing width, finite differences of the
map; ``--accuracy --eps --fd`` runs only those parts).
"""
import json
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402
from hybridgait.analysis import section_map  # noqa: E402
from hybridgait.control import PAPER_GAINS, TwistingWalkingController  # noqa: E402

OUT = Path(__file__).resolve().parent / "output"
TOL = hg.Tolerances(rtol=1e-9, atol=1e-11, newton=1e-7)
#: The compiled closed loop when numba is installed (``--scipy`` forces the reference).
BACKEND = "fast" if fast.available() and "--scipy" not in sys.argv else "scipy"
GAIN_SCALES = (0.5, 0.75, 1.0, 1.5, 2.0)
if BACKEND == "scipy" and __name__ == "__main__":
    print("on the scipy path (numba not installed, or --scipy): the scan takes about 14 min; "
          "pip install -e '.[fast]' for the compiled closed loop", flush=True)
ALPHAS = (0.5, 0.6, 0.7, 0.8, 0.9)


def controller(robot, scale=1.0, **kw):
    g = tuple(scale * k for k in PAPER_GAINS)
    return TwistingWalkingController(robot, gains=(g, g), **kw)


def cycle(robot, ctrl, guess=None, tol=TOL, warmup=3):
    """Fixed point of the closed-loop map; ``guess`` (a post-impact state) or the rest
    pose walked ``warmup`` steps."""
    x = ctrl.start_state() if guess is None else np.asarray(guess, float)
    if guess is None:
        for _ in range(warmup):
            r = hg.step_map(robot, x, controller=ctrl, tol=tol, backend=BACKEND)
            if not r.success:
                break
            x = r.state
    return hg.find_limit_cycle(robot, x, controller=ctrl, tol=tol, backend=BACKEND)


def row(label, value, lc, seconds, ctrl=None):
    out = dict(parameter=label, value=value, success=bool(lc.success), seconds=round(seconds, 1))
    if lc.success:
        out.update(step_time=lc.step_time, step_length=lc.step_length,
                   state=[float(v) for v in lc.state],
                   multipliers=[[float(m.real), float(m.imag)] for m in lc.multipliers])
        if ctrl is not None:
            # Contact along the cycle (the scan's robot records violations only).
            traj = hg.simulate(lc.model, lc.state, steps=1, controller=ctrl, tol=TOL, backend=BACKEND)
            cop, ry = traj.signals["cop"], traj.signals["grf"][:, 1]
            out.update(cop=[float(np.min(cop)), float(np.max(cop))], min_ry=float(np.min(ry)),
                       contact_ok=bool(np.all(traj.signals["contact_ok"])),
                       max_torque=float(np.abs(traj.signals["torques"]).max()))
    else:
        out["message"] = lc.message
    return out


def describe(r):
    head = f"{r['parameter']:>6s} = {r['value']:<5g}"
    if not r["success"]:
        return f"{head} failed: {r['message']}"
    m = [complex(a, b) for a, b in r["multipliers"]]
    s = ", ".join(f"{z.real:+.4f}" if abs(z.imag) < 1e-12 else f"{z.real:+.4f}{z.imag:+.4f}j" for z in m[:4])
    c = (f"; CoP [{r['cop'][0]:+.3f}, {r['cop'][1]:+.3f}] m{'' if r['contact_ok'] else ' (leaves the foot)'}"
         if "cop" in r else "")
    return (f"{head} T = {r['step_time']:.4f} s, q1* = {r['state'][0]:+.5f}, q2* = {r['state'][1]:+.5f}, "
            f"dq1* = {r['state'][6]:+.5f}; multipliers {s}, ...{c} ({r['seconds']:.0f} s)")


def scan(robot):
    rows = []
    nominal = None
    for label, values, make in (("gain", GAIN_SCALES, lambda v: controller(robot, v)),
                                ("alpha", ALPHAS, lambda v: controller(robot, alpha=v))):
        # Continue outwards from the nominal value in both directions.
        i0 = values.index(1.0 if label == "gain" else 0.7)
        order = [i0] + list(range(i0 + 1, len(values))) + list(range(i0 - 1, -1, -1))
        guesses = {}
        for i in order:
            v = values[i]
            nb = i - 1 if i > i0 else i + 1
            guess = nominal if i == i0 else guesses.get(nb)
            t0 = time.perf_counter()
            if i == i0 and nominal is not None:
                rows.append(dict(rows[0], parameter=label, value=v))
                guesses[i] = nominal
                print(describe(rows[-1]), flush=True)
                continue
            ctrl = make(v)
            lc = cycle(robot, ctrl, guess)
            rows.append(row(label, v, lc, time.perf_counter() - t0, ctrl))
            print(describe(rows[-1]), flush=True)
            if lc.success:
                guesses[i] = lc.state
                if nominal is None:
                    nominal = lc.state
    rows.sort(key=lambda r: (r["parameter"], r["value"]))
    return rows


def figure(rows, path):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex="col")
    for col, label, xlabel in ((0, "gain", "gain scale c  (k1 = k2 = c * paper gains)"),
                               (1, "alpha", r"$\alpha$ (paper gains)")):
        rs = [r for r in rows if r["parameter"] == label and r["success"]]
        v = np.array([r["value"] for r in rs])
        m = np.array([[abs(complex(a, b)) for a, b in r["multipliers"]] for r in rs])
        ax = axes[0, col]
        bad = np.array([not r.get("contact_ok", True) for r in rs])
        for j in range(min(5, m.shape[1])):
            line, = ax.semilogy(v, m[:, j], "-", label=f"|lambda_{j + 1}|")
            ax.semilogy(v[~bad], m[~bad, j], "o", ms=4, color=line.get_color())
            ax.semilogy(v[bad], m[bad, j], "o", ms=5, mfc="none", color=line.get_color())
        ax.set_ylabel("|multiplier|")
        ax.legend(fontsize=7)
        ax.grid(True, which="both", lw=0.3)
        ax = axes[1, col]
        st = np.array([r["state"] for r in rs])
        for j, name in ((0, "q1"), (1, "q2"), (3, "q4"), (6, "dq1"), (7, "dq2"), (8, "dq3")):
            ax.plot(v, st[:, j], "o-", ms=4, label=name)
        ax.set_ylabel("fixed point (rad, rad/s)")
        ax.set_xlabel(xlabel)
        ax.legend(fontsize=7, ncol=2)
        ax.grid(True, lw=0.3)
    fig.suptitle("Closed-loop Poincare map of the 7-link biped (pinned impact, offset 5 mm); "
                 "open markers: CoP leaves the foot on the cycle", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fd_map_jacobian(robot, ctrl, z, h, tol):
    """Central differences of the section map with step ``h`` (absolute)."""
    cols = []
    for j in range(z.size):
        e = np.zeros(z.size)
        e[j] = h
        fp, _ = section_map(robot, z + e, tol=tol, controller=ctrl)
        fm, _ = section_map(robot, z - e, tol=tol, controller=ctrl)
        cols.append((fp - fm) / (2 * h))
    return np.column_stack(cols)


def accuracy(robot, parts=("tol", "eps", "fd")):
    """How well the multipliers are determined: integration tolerance, smoothing
    width of the law, and finite-difference Jacobians of the map with several steps."""
    ctrl = controller(robot)
    lc = cycle(robot, ctrl)
    print("nominal, rtol 1e-9, variational:", np.array2string(lc.multipliers.real, precision=6))
    for rtol in (1e-8, 1e-10) if "tol" in parts else ():
        t0 = time.perf_counter()
        tol = hg.Tolerances(rtol=rtol, atol=rtol * 1e-2, newton=1e-8)
        lc2 = cycle(robot, ctrl, lc.state, tol=tol)
        print(f"rtol {rtol:g}, variational: {np.array2string(lc2.multipliers.real, precision=6)} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    for eps in (1e-5, 1e-7) if "eps" in parts else ():
        t0 = time.perf_counter()
        lc2 = cycle(robot, controller(robot, smoothing=eps), lc.state)
        print(f"smoothing {eps:g}: {np.array2string(lc2.multipliers.real, precision=6)} "
              f"(fixed point moves {np.abs(lc2.state - lc.state).max():.1e}; {time.perf_counter() - t0:.0f} s)",
              flush=True)
    sec = robot.section()
    z = sec.reduce(lc.state)
    for rtol, h in ((1e-10, 1e-4), (1e-10, 1e-5), (1e-10, 1e-6)) if "fd" in parts else ():
        t0 = time.perf_counter()
        J = fd_map_jacobian(robot, ctrl, z, h, hg.Tolerances(rtol=rtol, atol=rtol * 1e-2))
        ev = np.linalg.eigvals(J)
        ev = ev[np.argsort(-np.abs(ev))]
        print(f"finite differences, rtol {rtol:g}, step {h:g}: {np.array2string(ev.real, precision=6)}  "
              f"|J - J_var|_max = {np.abs(J - lc.jacobian).max():.2e} ({time.perf_counter() - t0:.0f} s)",
              flush=True)


def main(argv=()):
    robot = hg.Biped7()
    OUT.mkdir(exist_ok=True)
    if "--accuracy" in argv:
        parts = [a for a in ("tol", "eps", "fd") if f"--{a}" in argv]
        accuracy(robot, parts or ("tol", "eps", "fd"))
        print("wrote nothing (accuracy table only)")
        return
    if "--quick" in argv:
        t0 = time.perf_counter()
        lc = cycle(robot, controller(robot))
        r = row("gain", 1.0, lc, time.perf_counter() - t0)
        print(describe(r))
        if lc.success:
            print("  fixed point:", ", ".join(f"{n}={v:+.5f}" for n, v in zip(robot.state_names, lc.state)))
            print("  multipliers:", np.array2string(lc.multipliers, precision=4))
        print("wrote nothing (nominal cycle only)")
        return
    # Contact conditions are recorded, not enforced, so that the cycle is found even
    # where the CoP leaves the foot (reported per row and in the figure).
    robot = hg.Biped7(check_contact=False)
    t0 = time.perf_counter()
    ctrl0 = controller(robot, target_offset=0.0)
    lc0 = cycle(robot, ctrl0)
    r0 = row("offset", 0.0, lc0, time.perf_counter() - t0, ctrl0)
    print("paper target (offset 0):", describe(r0))
    rows = scan(robot)
    path = OUT / "biped7_poincare.json"
    path.write_text(json.dumps(dict(rows=rows, paper_target=r0), indent=1))
    print(f"wrote {path}")
    fig = OUT / "biped7_poincare.png"
    figure(rows, fig)
    print(f"wrote {fig}")


if __name__ == "__main__":
    main(sys.argv[1:])
