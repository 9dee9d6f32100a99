"""Writing walking animations to GIF: ``python benchmarks/animation.py``.

Times :func:`hybridgait.plotting.save_animation` (which draws the frames itself: the
still part of a fixed view once, the walker blitted onto it, one shared palette)
against matplotlib's own ``anim.save(..., writer=PillowWriter)`` on the same
animation, the baseline run in this process, and prints seconds per frame, the ratio
and both file sizes.  Cases: the compass gait and the kneed walker for four steps (a
fixed view) and the compass gait for twelve steps (the view follows the hip, so
every frame is redrawn); and, for the kneed walker, the notebook player of
:func:`hybridgait.plotting.inline` against ``anim.to_jshtml()``.
"""
import statistics
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import animation as mpl_animation  # noqa: E402

import hybridgait as hg  # noqa: E402
from hybridgait.plotting import animate, inline, save_animation  # noqa: E402

CASES = [("compass, 4 steps", hg.CompassGait, 4), ("kneed, 4 steps", hg.KneedWalker, 4),
         ("compass, 12 steps (follow)", hg.CompassGait, 12)]


def _timed(fn, rounds):
    out = []
    for _ in range(rounds):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main(rounds=3):
    print(f"{'case':28s} {'frames':>6s} {'baseline s/frame':>17s} {'library s/frame':>16s} "
          f"{'ratio':>6s} {'baseline kB':>12s} {'library kB':>11s}")
    players = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, cls, steps in CASES:
            model = cls()
            cycle = hg.find_limit_cycle(model)
            traj = hg.simulate(model, cycle.state, steps=steps, max_step=0.02)
            anim = animate(model, traj)
            n = anim.hybridgait_frames.n_frames
            a, b = Path(tmp) / "baseline.gif", Path(tmp) / "library.gif"
            base = _timed(lambda: anim.save(str(a), writer=mpl_animation.PillowWriter(fps=30), dpi=80),
                          rounds)
            lib = _timed(lambda: save_animation(anim, b), rounds)
            print(f"{name:28s} {n:6d} {base / n:17.4f} {lib / n:16.4f} {base / lib:6.1f} "
                  f"{a.stat().st_size / 1024:12.0f} {b.stat().st_size / 1024:11.0f}")
            if cls is hg.KneedWalker:
                html = {}
                base = _timed(lambda: html.__setitem__("base", anim.to_jshtml(fps=30)), 1)
                lib = _timed(lambda: html.__setitem__("lib", inline(anim, close=False)._repr_html_()), 1)
                players.append((name, n, base, lib, len(html["base"]), len(html["lib"])))
            plt.close("all")
    for name, n, base, lib, sb, sl in players:
        print(f"notebook player, {name}: to_jshtml {base:.1f} s, {sb / 1e6:.1f} MB; "
              f"inline {lib:.1f} s, {sl / 1e6:.1f} MB ({base / lib:.1f}x faster)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
