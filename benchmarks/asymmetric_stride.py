"""Stride map of the asymmetric compass gait on both backends: ``python benchmarks/asymmetric_stride.py``.

Times ``step_map`` (one stride: two heel strikes, the first inside the map) of
``AsymmetricCompassGait(m2=5.2)`` from its limit cycle on the reference and the fast
backend, interleaved in rounds so that both see the same machine load, and prints
the medians and their ratio (the reference is the baseline run in this process).  It
also compares the compass gait's step map, the same equations with one footfall, to
show what the second phase costs.
"""
import statistics
import time

import hybridgait as hg
from hybridgait import fast

TOL = hg.Tolerances()  # the library's defaults (rtol 1e-11)


def _rounds(m, x, backend, number):
    t = time.perf_counter()
    for _ in range(number):
        hg.step_map(m, x, tol=TOL, backend=backend)
    return (time.perf_counter() - t) / number


def main(rounds=15):
    for m in (hg.AsymmetricCompassGait(m2=5.2), hg.CompassGait()):
        x = hg.find_limit_cycle(m, tol=TOL).state
        fast.warm_up(m)
        ref, fst = [], []
        for _ in range(rounds):
            ref.append(_rounds(m, x, "scipy", 10))
            fst.append(_rounds(m, x, "fast", 500))
        r, f = statistics.median(ref), statistics.median(fst)
        print(f"{type(m).__name__:22s} reference {1e3 * r:7.3f} ms | fast {1e6 * f:7.1f} us | "
              f"reference / fast {r / f:6.1f}")


if __name__ == "__main__":
    main()
