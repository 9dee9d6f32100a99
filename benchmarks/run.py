"""Benchmarks of hybridgait's backends: ``python benchmarks/run.py [--quick] [--json PATH]``.

In one process, per model (compass gait, simplest walker, kneed walker; the 7-link
biped closed by the walking controller of Machado et al.):

* one step map and one Newton solve on the lambdify baseline
  (``lambdify_baseline.py``, where one exists), the reference path
  (``backend="scipy"``) and the fast path (``backend="fast"``);
* a 200-point continuation in the slope (``continue_cycles``, pseudo-arclength with a
  fixed step, no bifurcation detection) on the reference and the fast path;
* a 1000-map sweep (independent maps of perturbed cycle states) on each, and for
  the compass gait on the plain C reference (``c_reference.py``, built with gcc
  into a temporary directory);
* for the 7-link biped, one closed-loop step on the three paths, a Newton solve, a
  200-point continuation in the commanded step length (``controller=``) and a
  sweep on the fast path (the baseline's and the reference's sweeps are timed on a
  few maps and scaled), the step cost against the width of the law's smoothing
  layer, and one step with the super-twisting law (a law with internal states);
* for the kneed walker, the brute-force bifurcation diagram (1000 slopes x 200
  iterates) on the fast path with 2 threads;
* the peak resident memory of a 10^5-map streamed sweep (in a child process, next
  to a 10^3-map one), and the cold (empty cache) and warm start of the fast path
  (child processes with their own cache directory).

Times are medians over ``--repeats`` repeats.  Prints a table and writes JSON
(default ``benchmarks/results/latest.json``, not committed).  The machine is
shared: run it when nothing else is running, and read ratios, not absolute times.
The table's ratios are ratios of medians taken one after the other; the baseline
against the reference is also measured interleaved (``paired``: the median of
per-pair ratios, robust to the machine's speed drifting between the two).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import hybridgait as hg  # noqa: E402
from hybridgait import fast  # noqa: E402

TOL = hg.Tolerances(rtol=1e-10, atol=1e-10)
#: Arclength step of the 200-point continuation, small enough that every point exists.
CONT_STEP = {"compass gait": 2e-5, "simplest walker": 2e-5, "kneed walker": 2e-5}
#: The biped's continuation in the commanded step length (m, with the state's arclength).
BIPED_CONT_STEP = 2e-4


def timed(fn, repeats, number=1):
    """Median seconds per call over ``repeats`` repeats of ``number`` calls."""
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        ts.append((time.perf_counter() - t) / number)
    return statistics.median(ts)


def paired(fa, fb, repeats, number=1):
    """``(median a, median b, median of a/b)``, seconds per call, with the repeats of
    ``fa`` and ``fb`` interleaved (a b a b ...): a ratio of two medians taken one after
    the other moves with the machine's speed between them (seen here: the simplest
    walker's baseline map from 1.7 to 2.8 ms across runs); each pair's ratio does not."""
    ta, tb = [], []
    for _ in range(repeats):
        for f, ts in ((fa, ta), (fb, tb)):
            t = time.perf_counter()
            for _ in range(number):
                f()
            ts.append((time.perf_counter() - t) / number)
    return statistics.median(ta), statistics.median(tb), statistics.median(a / b for a, b in zip(ta, tb))


def perturbed(model, cycle, n, rng, scale=0.01):
    sec = model.hybrid.section
    z = sec.reduce(cycle.state)
    return np.array([sec.lift(z * (1 + scale * rng.standard_normal(z.size))) for _ in range(n)])


def models(names):
    out = {}
    if "compass" in names:
        out["compass gait"] = hg.CompassGait()
    if "simplest" in names:
        out["simplest walker"] = hg.SimplestWalker()
    if "kneed" in names:
        from hybridgait.models import KneedWalker

        out["kneed walker"] = KneedWalker()
    return out


def bench_model(label, model, args, rng):
    from lambdify_baseline import baseline_for

    r = {"model": label}
    cycle = hg.find_limit_cycle(model, tol=TOL)
    x = cycle.state
    guess = perturbed(model, cycle, 1, rng, 1e-3)[0]
    try:
        base = baseline_for(model, tol=TOL)
    except ValueError:
        base = None
    rep = args.repeats
    fast.warm_up(model)
    # -- one step map ------------------------------------------------------------------
    if base is not None:
        r["step_baseline"] = timed(lambda: base.step(x), rep, 3)
    r["step_scipy"] = timed(lambda: hg.step_map(model, x, tol=TOL), rep, 5)
    if base is not None:  # the ratio again, interleaved (see paired)
        *_, r["step_ratio_paired"] = paired(lambda: base.step(x), lambda: hg.step_map(model, x, tol=TOL),
                                            2 * rep, 3)
    r["step_fast"] = timed(lambda: hg.step_map(model, x, tol=TOL, backend="fast"), rep, 200)
    # -- one Newton solve from a nearby guess ------------------------------------------------
    if base is not None:
        r["newton_baseline"] = timed(lambda: base.find_limit_cycle(guess), max(1, rep // 2))
    r["newton_scipy"] = timed(lambda: hg.find_limit_cycle(model, guess, tol=TOL), max(1, rep // 2))
    r["newton_fast"] = timed(lambda: hg.find_limit_cycle(model, guess, tol=TOL, backend="fast"), rep, 5)
    lf = hg.find_limit_cycle(model, guess, tol=TOL, backend="fast")
    r["newton_fast_iterations"] = lf.iterations
    # -- 200-point continuation in the slope (pseudo-arclength, fixed step, no detection) --------
    # The baseline has no continuation; scipy and fast follow the same branch.
    from hybridgait.analysis import continue_cycles

    n_cont = 200 if not args.quick else 50
    ckw = dict(start=cycle, stop=model.gamma + 1.0, step=CONT_STEP[label], max_step=CONT_STEP[label],
               max_points=n_cont, tol=TOL, detect=False)
    cont = {}
    for be in ("scipy", "fast"):
        t = time.perf_counter()
        cont[be] = continue_cycles(model, "gamma", backend=be, **ckw)
        r[f"cont_{be}"] = time.perf_counter() - t
    r["cont_points"] = len(cont["fast"])
    r["cont_points_scipy"] = len(cont["scipy"])
    if len(cont["fast"]) == len(cont["scipy"]):
        r["cont_max_value_diff"] = float(np.max(np.abs(cont["fast"].values - cont["scipy"].values)))
    # -- 1000-map sweep ----------------------------------------------------------------
    n_sweep = args.sweep
    X = perturbed(model, cycle, n_sweep, rng)
    n_slow = n_sweep if not args.quick else 50
    if base is not None:
        t = timed(lambda: [base.step(xi) for xi in X[:n_slow]], 1)
        r["sweep_baseline"] = t * n_sweep / n_slow
    t = timed(lambda: [hg.step_map(model, xi, tol=TOL) for xi in X[:n_slow]], 1)
    r["sweep_scipy"] = t * n_sweep / n_slow
    if base is not None:  # the sweep's maps in 10 interleaved blocks (see paired)
        blocks = iter(np.array_split(X[:n_slow], 10))
        pairs = []
        for Xb in blocks:
            a, b, _ = paired(lambda: [base.step(xi) for xi in Xb],
                             lambda: [hg.step_map(model, xi, tol=TOL) for xi in Xb], 1)
            pairs.append(a / b)
        r["sweep_ratio_paired"] = statistics.median(pairs)
    r["sweep_fast_1"] = timed(lambda: fast.step_map_batch(model, X, tol=TOL, workers=1), rep)
    r["sweep_fast_2"] = timed(lambda: fast.step_map_batch(model, X, tol=TOL, workers=2), rep)
    r["sweep_n"] = n_sweep
    if label == "compass gait":
        import c_reference

        exe = c_reference.build()
        c = c_reference.run(exe, x, model.p, TOL, model.max_step_time, 20 * n_sweep)
        r["c_per_map"] = c["seconds_per_map"]
        r["c_max_state_diff"] = float(np.max(np.abs(c["state"] - hg.step_map(model, x, tol=TOL).state)))
    if label == "kneed walker" and not args.quick:
        slopes = np.linspace(0.02, 0.07, 1000)
        X0 = np.tile(x, (slopes.size, 1))
        t = time.perf_counter()
        res = fast.step_map_batch(model, X0, params={"gamma": slopes}, steps=200, keep=32, tol=TOL,
                                  workers=2, chunk=25)
        r["bifurcation_1000x200_fast_2"] = time.perf_counter() - t
        r["bifurcation_completed"] = int(np.sum(res.success))
    return r


def bench_biped7(args, rng):
    """The 7-link biped closed by the walking controller (default law, eq. 20): baseline,
    reference and fast step maps; a Newton solve and a sweep on the fast path; the
    cost of the law's smoothing layer."""
    from lambdify_baseline import LambdifyBiped7

    from hybridgait.control import TwistingWalkingController

    robot = hg.Biped7()
    ctrl = TwistingWalkingController(robot)
    tol = hg.Tolerances(rtol=1e-9, atol=1e-11, newton=1e-7)  # examples/biped7_poincare.py
    x = ctrl.start_state()
    fast.warm_up(robot, ctrl)
    base = LambdifyBiped7(robot, ctrl, tol=tol)
    slow_reps = 1 if args.quick else max(1, args.repeats // 2)
    r = {"model": "7-link biped"}
    r["step_baseline"] = timed(lambda: base.step(x), slow_reps)
    r["step_scipy"] = timed(lambda: hg.step_map(robot, x, controller=ctrl, tol=tol), slow_reps)
    r["step_fast"] = timed(lambda: hg.step_map(robot, x, controller=ctrl, tol=tol, backend="fast"),
                           args.repeats)
    ref = hg.step_map(robot, x, controller=ctrl, tol=tol)
    got = hg.step_map(robot, x, controller=ctrl, tol=tol, backend="fast")
    r["step_nfev_scipy"], r["step_nfev_fast"] = ref.nfev, got.nfev
    r["step_max_state_diff"] = float(np.max(np.abs(ref.state - got.state)))
    # Newton from three steps into the walk (as examples/biped7_poincare.py).
    x3 = x
    for _ in range(3):
        x3 = hg.step_map(robot, x3, controller=ctrl, tol=tol, backend="fast").state
    lc = hg.find_limit_cycle(robot, x3, controller=ctrl, tol=tol, backend="fast")
    r["newton_fast"] = timed(lambda: hg.find_limit_cycle(robot, x3, controller=ctrl, tol=tol,
                                                         backend="fast"), slow_reps)
    r["newton_fast_iterations"] = lc.iterations
    r["newton_fast_multipliers"] = [float(abs(m)) for m in lc.multipliers]
    if not args.quick:
        r["newton_scipy"] = timed(lambda: hg.find_limit_cycle(robot, x3, controller=ctrl, tol=tol), 1)
    # Continuation in the commanded step length (a gait parameter of the controller),
    # pseudo-arclength with a fixed step, no detection; the reference runs a few points,
    # scaled to the fast branch's length (about 40 s a point).
    from hybridgait.analysis import continue_cycles

    n_cont = 200 if not args.quick else 20
    ckw = dict(start=lc, stop=0.2, step=BIPED_CONT_STEP, max_step=BIPED_CONT_STEP, controller=ctrl,
               tol=tol, detect=False)
    t = time.perf_counter()
    br = continue_cycles(robot, "step_length", backend="fast", max_points=n_cont, **ckw)
    r["cont_fast"] = time.perf_counter() - t
    r["cont_points"] = len(br)
    r["cont_values"] = [float(br.values[0]), float(br.values[-1])]
    r["cont_status"] = br.message
    if not args.quick:
        n_ref = 3
        t = time.perf_counter()
        bs = continue_cycles(robot, "step_length", max_points=n_ref, **ckw)
        r["cont_scipy"] = (time.perf_counter() - t) * (len(br) - 1) / (len(bs) - 1)
        r["cont_points_scipy"] = len(bs)
        r["cont_max_value_diff"] = float(np.max(np.abs(bs.values - br.values[:len(bs)])))
    # Sweep: independent maps from rest poses of step lengths and hip ratios within 2 %
    # of the nominal ones; the baseline and the reference run ``n_slow`` of them, scaled
    # to the sweep's size.
    from hybridgait.models.biped7 import relabel

    n = args.sweep if not args.quick else 200
    n_slow = 5 if args.quick else 20
    X = np.array([relabel(np.concatenate([robot.double_support_pose(0.15 * (1 + 0.02 * a), 0.7 * (1 + 0.02 * b)),
                                          np.zeros(6)]))
                  for a, b in rng.uniform(-1, 1, (n, 2))])
    r["sweep_n"] = n
    r["sweep_fast_1"] = timed(lambda: fast.step_map_batch(robot, X, controller=ctrl, tol=tol, workers=1,
                                                          chunk=8), 1)
    r["sweep_fast_2"] = timed(lambda: fast.step_map_batch(robot, X, controller=ctrl, tol=tol, workers=2,
                                                          chunk=8), 1)
    r["sweep_scipy"] = n / n_slow * timed(
        lambda: [hg.step_map(robot, xi, controller=ctrl, tol=tol) for xi in X[:n_slow]], 1)
    r["sweep_baseline"] = n / n_slow * timed(lambda: [base.step(xi) for xi in X[:n_slow]], 1)
    r["sweep_slow_measured"] = n_slow
    # The law is Hoelder at y = 0: the smoothing width sets the stiffness of the loop.
    layer = []
    for eps in (1e-6, 1e-5, 1e-4, 1e-3):
        c = TwistingWalkingController(robot, smoothing=eps)
        res = hg.step_map(robot, x, controller=c, tol=tol, backend="fast")
        traj = hg.simulate(robot, x, controller=c, tol=tol, backend="fast")
        h = np.diff(traj.t)
        layer.append({"smoothing": eps, "nfev": res.nfev, "accepted_steps": len(traj.t) - 2,
                      "min_step": float(h[h > 0].min()), "step_time": res.step_time,
                      "fast_ms": 1e3 * timed(lambda: hg.step_map(robot, x, controller=c, tol=tol,
                                                                 backend="fast"), args.repeats)})
    r["smoothing_study"] = layer
    # A law with internal states: the super-twisting law's 6 integral states ride in the
    # phase state (18 states) on both paths.
    from hybridgait.control import SuperTwistingLaw

    st = TwistingWalkingController(robot, law=SuperTwistingLaw(2.5, 1.0, 0.5))
    ref = hg.step_map(robot, x, controller=st, tol=tol)
    got = hg.step_map(robot, x, controller=st, tol=tol, backend="fast")
    r["super_twisting"] = {
        "scipy_ms": 1e3 * timed(lambda: hg.step_map(robot, x, controller=st, tol=tol), slow_reps),
        "fast_ms": 1e3 * timed(lambda: hg.step_map(robot, x, controller=st, tol=tol, backend="fast"),
                               args.repeats),
        "nfev_scipy": ref.nfev, "nfev_fast": got.nfev, "status": got.status,
        "max_state_diff": float(np.max(np.abs(ref.state - got.state)))}
    return r


_MEM_CHILD = r"""
import resource, sys, numpy as np, hybridgait as hg
from hybridgait import fast
m = hg.CompassGait(); tol = hg.Tolerances(rtol=1e-10, atol=1e-10)
fast.warm_up(m)
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
n = int(sys.argv[1]); x = m.default_guess(); done = 0
rng = np.random.default_rng(0)
def states(k):
    return x * (1 + 0.001 * rng.standard_normal((k, 4)))
# Streamed: states made and results reduced chunk by chunk; nothing per map is kept.
for lo in range(0, n, 10000):
    k = min(10000, n - lo)
    for _, part in fast.iter_step_map_batch(m, states(k), tol=tol, chunk=500):
        done += int(part.success.sum())
print(base, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, done)
"""

_START_CHILD = r"""
import time; t = time.perf_counter()
import hybridgait as hg
from hybridgait import fast
from hybridgait.models import KneedWalker
m = {"compass": hg.CompassGait(), "kneed": KneedWalker()}[__import__("sys").argv[1]]
w = fast.warm_up(m)
print(time.perf_counter() - t, w)
"""


def child(code, *argv, env=None):
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                         check=True, env=env)
    return [float(v) for v in out.stdout.split()]


def bench_process(args):
    r = {}
    for n in (1000, 100_000 if not args.quick else 10_000):
        base, peak, done = child(_MEM_CHILD, str(n))
        r[f"peak_rss_mb_{n}"] = peak / 1024
        r[f"rss_growth_mb_{n}"] = (peak - base) / 1024
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, HYBRIDGAIT_CACHE_DIR=d)
        for name in ("compass",) + (() if args.quick else ("kneed",)):
            r[f"cold_start_s_{name}"] = child(_START_CHILD, name, env=env)[0]
            r[f"warm_start_s_{name}"] = child(_START_CHILD, name, env=env)[0]
    return r


def ratio(a, b):
    return a / b if a and b else float("nan")


def table(rows, proc):
    lines = []
    hdr = f"| {'model':16} | {'what':28} | {'baseline':>10} | {'scipy':>10} | {'fast':>10} | {'base/scipy':>10} | {'base/fast':>10} | {'scipy/fast':>10} |"
    lines += [hdr, "|" + "|".join("-" * (len(c)) for c in hdr.split("|")[1:-1]) + "|"]

    def ms(v):
        return f"{1e3 * v:10.3f}" if v == v and v is not None else f"{'-':>10}"

    for r in rows:
        for what, kb, ks, kf in (("step map (ms)", "step_baseline", "step_scipy", "step_fast"),
                                 ("Newton solve (ms)", "newton_baseline", "newton_scipy", "newton_fast"),
                                 (f"{r.get('cont_points', 200)}-pt continuation (ms)", "cont_baseline",
                                  "cont_scipy", "cont_fast"),
                                 (f"{r['sweep_n']}-map sweep, 2 thr (ms)", "sweep_baseline", "sweep_scipy",
                                  "sweep_fast_2")):
            b, s, f = (r.get(k, float("nan")) for k in (kb, ks, kf))
            lines.append(f"| {r['model']:16} | {what:28} | {ms(b)} | {ms(s)} | {ms(f)} | "
                         f"{ratio(b, s):10.1f} | {ratio(b, f):10.1f} | {ratio(s, f):10.1f} |")
    lines.append("")
    for r in rows:
        n = r["sweep_n"]
        per1, per2 = r["sweep_fast_1"] / n, r["sweep_fast_2"] / n
        line = (f"- {r['model']}: fast sweep {1e6 * per1:.1f} us/map on 1 thread, {1e6 * per2:.1f} us/map "
                f"on 2 threads (speed-up {per1 / per2:.2f}); Newton on the fast path "
                f"{r['newton_fast_iterations']} iterations")
        if "step_ratio_paired" in r:
            line += (f"; base/scipy interleaved: step map {r['step_ratio_paired']:.2f}, sweep "
                     f"{r['sweep_ratio_paired']:.2f}")
        if "c_per_map" in r:
            line += (f"; plain C {1e6 * r['c_per_map']:.1f} us/map (fast/C = {per1 / r['c_per_map']:.2f} on one "
                     f"core; C and library states differ by {r['c_max_state_diff']:.1e})")
        if "bifurcation_1000x200_fast_2" in r:
            line += (f"; bifurcation diagram 1000 slopes x 200 iterates: {r['bifurcation_1000x200_fast_2']:.1f} s "
                     f"on 2 threads ({r['bifurcation_completed']} slopes walked all 200 steps)")
        if "cont_points" in r:
            line += (f"; continuation {r['cont_points']} points fast, {r.get('cont_points_scipy', 0)} scipy"
                     + (f" (parameter values differ by {r['cont_max_value_diff']:.1e})"
                        if "cont_max_value_diff" in r else ""))
        if "smoothing_study" in r and "cont_values" in r:
            line += (f"; step-length continuation from {r['cont_values'][0]:.4f} to "
                     f"{r['cont_values'][1]:.4f} m ({r.get('cont_status', '')})" + (f", the reference's scaled from its first "
                                                     f"{r['cont_points_scipy']} points"
                                                     if "cont_points_scipy" in r else ""))
        if "smoothing_study" in r:
            line += (f"; one step: {r['step_nfev_scipy']} right-hand sides on the reference, "
                     f"{r['step_nfev_fast']} on the fast path, end states {r['step_max_state_diff']:.1e} apart; "
                     f"baseline and reference sweeps scaled from {r['sweep_slow_measured']} maps; "
                     f"multipliers |lambda| {', '.join(f'{m:.4f}' for m in r['newton_fast_multipliers'])}")
            lines.append(line)
            lines.append("  smoothing layer of the law (eq. 20), one step on the fast path:")
            for e in r["smoothing_study"]:
                lines.append(f"  - eps {e['smoothing']:.0e}: {e['nfev']} rhs, {e['accepted_steps']} steps, "
                             f"smallest {e['min_step']:.2e} s, {e['fast_ms']:.2f} ms, step time "
                             f"{e['step_time']:.9f} s")
            if "super_twisting" in r:
                e = r["super_twisting"]
                lines.append(f"  super-twisting law (2.5, 1.0, 0.5), one step: {e['scipy_ms']:.1f} ms reference, "
                             f"{e['fast_ms']:.2f} ms fast (ratio {e['scipy_ms'] / e['fast_ms']:.0f}), "
                             f"{e['nfev_scipy']} / {e['nfev_fast']} rhs, {e['status']}, end states "
                             f"{e['max_state_diff']:.1e} apart")
            continue
        lines.append(line)
    for k, v in proc.items():
        lines.append(f"- {k}: {v:.3g}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="compass,simplest,kneed,biped7")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sweep", type=int, default=1000)
    ap.add_argument("--quick", action="store_true", help="fewer slow-path maps, no 1e5 sweep")
    ap.add_argument("--json", default=str(HERE / "results" / "latest.json"))
    args = ap.parse_args(argv)
    rng = np.random.default_rng(2024)
    rows = [bench_model(label, m, args, rng) for label, m in models(args.models.split(",")).items()]
    if "biped7" in args.models:
        rows.append(bench_biped7(args, rng))
    proc = bench_process(args)
    text = table(rows, proc)
    print(text)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"python": sys.version.split()[0], "numpy": np.__version__, "machine": platform.machine(),
            "cpus": os.cpu_count(), "load_average": os.getloadavg(), "rtol": TOL.rtol, "atol": TOL.atol}
    out.write_text(json.dumps({"meta": meta, "models": rows, "process": proc}, indent=2))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
