"""Walks on random slopes on both backends: ``python benchmarks/terrain.py``.

Times :func:`hybridgait.analysis.first_passage` of the compass gait (3 degrees) at a
slope spread small enough that no walk falls (every walk takes all its steps), so
that both backends do the same number of step maps, and prints the cost per
walker-step and the ratio.  The reference backend is the baseline run in this
process; rounds alternate so that both see the same machine load.  It also times the
plain compiled batch of the same number of maps (no terrain), to show what the
per-step Python around it costs (new parameter rows, the frame change, bookkeeping).
A second pair of rows times the same walks on floor steps as well (``height_sigma``,
small enough that no walk falls): the landing guard on an offset level.
"""
import statistics
import time

import numpy as np

import hybridgait as hg
from hybridgait import fast
from hybridgait.analysis import first_passage

WALKERS, STEPS, SIGMA, HEIGHT_SIGMA = 200, 50, 0.0005, 0.0002


def main(rounds=5):
    model = hg.CompassGait()
    cycle = hg.find_limit_cycle(model)
    fast.warm_up(model)
    ref, fst, bat, ref_h, fst_h = [], [], [], [], []
    X = np.tile(cycle.state, (WALKERS, 1))

    def walks(out, backend, walkers, **kw):
        t = time.perf_counter()
        r = first_passage(model, cycle, sigma=SIGMA, walkers=walkers, max_steps=STEPS, backend=backend,
                          **kw)
        out.append((time.perf_counter() - t) / (walkers * STEPS))
        assert r.failures == 0

    for _ in range(rounds):
        walks(ref, "scipy", WALKERS // 10)
        walks(fst, "fast", WALKERS)
        t = time.perf_counter()
        for _ in range(STEPS):
            fast.step_map_batch(model, X, chunk=WALKERS // 2)
        bat.append((time.perf_counter() - t) / (WALKERS * STEPS))
        walks(ref_h, "scipy", WALKERS // 10, height_sigma=HEIGHT_SIGMA)
        walks(fst_h, "fast", WALKERS, height_sigma=HEIGHT_SIGMA)
    r, f, b, rh, fh = (statistics.median(v) for v in (ref, fst, bat, ref_h, fst_h))
    print(f"compass gait, {WALKERS} walks x {STEPS} steps (reference: {WALKERS // 10} walks)")
    print(f"  reference first_passage {1e6 * r:8.1f} us per walker-step")
    print(f"  fast first_passage      {1e6 * f:8.1f} us per walker-step   reference / fast {r / f:6.1f}")
    print(f"  fast batch, no terrain  {1e6 * b:8.1f} us per map           terrain overhead {f / b:5.2f}x")
    print(f"  with floor steps (height_sigma {HEIGHT_SIGMA} m):")
    print(f"  reference first_passage {1e6 * rh:8.1f} us per walker-step   / slopes only {rh / r:5.2f}x")
    print(f"  fast first_passage      {1e6 * fh:8.1f} us per walker-step   reference / fast {rh / fh:6.1f}")


if __name__ == "__main__":
    main()
