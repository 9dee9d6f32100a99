"""Walks on random slopes on both backends: ``python benchmarks/terrain.py``.

Times :func:`hybridgait.analysis.first_passage` of the compass gait (3 degrees) at a
slope spread small enough that no walk falls (every walk takes all its steps), so
that both backends do the same number of step maps, and prints the cost per
walker-step and the ratio.  The reference backend is the baseline run in this
process; rounds alternate so that both see the same machine load.  It also times the
plain compiled batch of the same number of maps (no terrain), to show what the
per-step Python around it costs (new parameter rows, the frame change, bookkeeping).
"""
import statistics
import time

import numpy as np

import hybridgait as hg
from hybridgait import fast
from hybridgait.analysis import first_passage

WALKERS, STEPS, SIGMA = 200, 50, 0.0005


def main(rounds=5):
    model = hg.CompassGait()
    cycle = hg.find_limit_cycle(model)
    fast.warm_up(model)
    ref, fst, bat = [], [], []
    X = np.tile(cycle.state, (WALKERS, 1))
    for _ in range(rounds):
        t = time.perf_counter()
        r = first_passage(model, cycle, sigma=SIGMA, walkers=WALKERS // 10, max_steps=STEPS)
        ref.append((time.perf_counter() - t) / (WALKERS // 10 * STEPS))
        assert r.failures == 0
        t = time.perf_counter()
        f = first_passage(model, cycle, sigma=SIGMA, walkers=WALKERS, max_steps=STEPS, backend="fast")
        fst.append((time.perf_counter() - t) / (WALKERS * STEPS))
        assert f.failures == 0
        t = time.perf_counter()
        for _ in range(STEPS):
            fast.step_map_batch(model, X, chunk=WALKERS // 2)
        bat.append((time.perf_counter() - t) / (WALKERS * STEPS))
    r, f, b = (statistics.median(v) for v in (ref, fst, bat))
    print(f"compass gait, {WALKERS} walks x {STEPS} steps (reference: {WALKERS // 10} walks)")
    print(f"  reference first_passage {1e6 * r:8.1f} us per walker-step")
    print(f"  fast first_passage      {1e6 * f:8.1f} us per walker-step   reference / fast {r / f:6.1f}")
    print(f"  fast batch, no terrain  {1e6 * b:8.1f} us per map           terrain overhead {f / b:5.2f}x")


if __name__ == "__main__":
    main()
