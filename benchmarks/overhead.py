"""Python overhead of one ``step_map(..., backend="fast")`` call: ``python benchmarks/overhead.py``.

Per model, the compiled map alone (``run_packed`` on prepared buffers) and the whole
public call, interleaved in rounds of 200 calls; prints the minimum and the median
per call over the rounds and their difference (the Python around the compiled map).
"""
import statistics
import time

import numpy as np

import hybridgait as hg
from hybridgait import fast
from hybridgait.fast import _api
from hybridgait.models import KneedWalker

TOL = hg.Tolerances(rtol=1e-10, atol=1e-10)


def main(rounds=30, number=200):
    for m in (hg.CompassGait(), hg.SimplestWalker(), KneedWalker()):
        x = hg.find_limit_cycle(m, tol=TOL).state
        fast.warm_up(m)
        b = _api.bind(m)
        tolv = _api._tolv(TOL, 0.0, m.max_step_time)
        nf = b.nf
        out = np.empty(b.out_size)
        xx = np.ascontiguousarray(x, float)
        raw, full = [], []
        for _ in range(rounds):
            t = time.perf_counter()
            for _ in range(number):
                b.mod.run_packed(b.ptab, b.gtab, xx, b.p, 0, 1, tolv, 1, out)
            raw.append((time.perf_counter() - t) / number)
            t = time.perf_counter()
            for _ in range(number):
                hg.step_map(m, x, tol=TOL, backend="fast")
            full.append((time.perf_counter() - t) / number)
        print(f"{type(m).__name__:15s} compiled map: min {1e6 * min(raw):.1f} us, median "
              f"{1e6 * statistics.median(raw):.1f} | step_map(backend='fast'): min {1e6 * min(full):.1f} us, "
              f"median {1e6 * statistics.median(full):.1f} | Python overhead (min) "
              f"{1e6 * (min(full) - min(raw)):.1f} us")


if __name__ == "__main__":
    main()
