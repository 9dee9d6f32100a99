"""Accuracy of the 7-link biped's closed-loop step map against a tight-tolerance run:
``python benchmarks/biped7_map_accuracy.py [--states 60]``.

Inside the law's smoothing layer the closed loop is stiff and DOP853's error estimate
is not a reliable bound: the global error of one step map at a given tolerance has a
heavy tail.  For ``--states`` start states on the section near the nominal cycle
(relative perturbations of 1e-9, lifted onto the section), the script maps each state
on both backends at a working tolerance and once at rtol 1e-13 (fast path, the
"truth"), and prints per backend, tolerance and smoothing width the median, the 90 %
quantile and the largest error (max-norm of the post-impact state) and how many
states are off by more than 1e-8.  The numbers are accuracy, not time: the machine's
load does not matter.
"""
import argparse

import numpy as np

import hybridgait as hg
from hybridgait.control import TwistingWalkingController

TRUTH = hg.Tolerances(rtol=1e-13, atol=1e-15)


def states(robot, ctrl, n, rng):
    x0 = hg.step_map(robot, ctrl.start_state(), controller=ctrl, tol=hg.Tolerances(rtol=1e-9, atol=1e-11)).state
    sec = robot.section()
    z0 = sec.reduce(x0)
    return [sec.lift(z0 * (1 + 1e-9 * rng.standard_normal(z0.size))) for _ in range(n)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=60)
    args = ap.parse_args(argv)
    robot = hg.Biped7()
    print(f"{'smoothing':>9} | {'rtol':>6} | {'backend':>7} | {'median':>8} | {'90 %':>8} | {'max':>8} | > 1e-8")
    for eps in (1e-6, 1e-4):
        ctrl = TwistingWalkingController(robot, smoothing=eps)
        xs = states(robot, ctrl, args.states, np.random.default_rng(7))
        truth = [hg.step_map(robot, x, controller=ctrl, tol=TRUTH, backend="fast").state for x in xs]
        for rtol in (1e-9, 1e-10):
            tol = hg.Tolerances(rtol=rtol, atol=rtol * 1e-2)
            for backend in ("fast", "scipy"):
                e = np.array([np.abs(hg.step_map(robot, x, controller=ctrl, tol=tol, backend=backend).state - t).max()
                              for x, t in zip(xs, truth)])
                print(f"{eps:9.0e} | {rtol:6.0e} | {backend:>7} | {np.median(e):8.1e} | {np.quantile(e, 0.9):8.1e} | "
                      f"{e.max():8.1e} | {int(np.sum(e > 1e-8))} of {e.size}")


if __name__ == "__main__":
    main()
