"""The ``hybridgait`` command line.

::

    hybridgait models                                  # models, their parameters and units
    hybridgait cycle compass --gamma 0.05              # periodic gait and its multipliers
    hybridgait simulate kneed --steps 10 --animate walk.gif
    hybridgait continue kneed --param gamma --to 0.12 --plot diagram.png
    hybridgait sweep simplest --grid gamma=0.004:0.015:12 --out table.json
    hybridgait terrain compass --sigma 0.003 --backend fast   # falls on random slopes
    hybridgait terrain compass --sigma 0.0045 --chain 7 --backend fast   # and the Markov chain
    hybridgait terrain compass --sigma 0.006 --floor-steps --chain 7 --backend fast   # on floor steps
    hybridgait terrain rimless --sigma 0.008 --height-sigma 0.012 --chain 5   # on both at once
    hybridgait show cycle.json                         # a saved result

Every model parameter is an option (``--gamma 0.05``, ``--mH 12``).  ``--json``
prints a machine-readable result on stdout (progress bars go to stderr).  Bad input
gives one line ``hybridgait: error: ...`` on stderr and exit code 2; a computation
that does not succeed (no cycle, a fall) exits with 1 after printing its result.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys

__all__ = ["main", "MODELS"]

#: Command-line model names -> class names exported by :mod:`hybridgait`.
MODELS = {"compass": "CompassGait", "simplest": "SimplestWalker", "rimless": "RimlessWheel",
          "kneed": "KneedWalker", "biped7": "Biped7", "asymmetric": "AsymmetricCompassGait"}


#: Unit of each model parameter, by class name ("1": dimensionless; "": an option, not a
#: quantity).  ``hybridgait models`` prints them; tests check every parameter has one.
PARAM_UNITS = {
    "CompassGait": {"mH": "kg", "m": "kg", "a": "m", "b": "m", "gamma": "rad", "g": "m/s^2"},
    "AsymmetricCompassGait": {"mH": "kg", "m1": "kg", "a1": "m", "m2": "kg", "a2": "m", "l": "m",
                              "gamma": "rad", "g": "m/s^2"},
    "SimplestWalker": {"gamma": "rad"},
    "RimlessWheel": {"alpha": "rad", "l": "m", "gamma": "rad", "m": "kg", "I": "kg m^2",
                     "g": "m/s^2"},
    "KneedWalker": {"mu": "1", "mu1": "1", "mu2": "1", "beta": "1", "beta1": "1", "beta2": "1",
                    "beta3": "1", "gamma": "rad", "stance_leg": "", "heel_strike": "",
                    "m1": "kg", "a1": "m", "g": "m/s^2"},
    "Biped7": {**{f"l{i}": "m" for i in range(7)}, **{f"m{i}": "kg" for i in range(7)},
               "torso_com": "m", "g": "m/s^2", "impact": "", "check_contact": "", "friction": "1"},
}


def _unit_label(unit):
    if unit is None or unit == "":
        return ""
    return " [-]" if unit == "1" else f" [{unit}]"


class CliError(Exception):
    """Bad input: reported as one line and exit code 2."""


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        # No abbreviations: model parameters (--m, --a, --g) must never be taken for
        # a prefix of a command option (--max-step, --animate, --grid).
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise CliError(message)


def _model_class(name):
    import hybridgait

    if name not in MODELS:
        raise CliError(f"unknown model {name!r}; choose from {', '.join(MODELS)}")
    cls = getattr(hybridgait, MODELS[name], None)
    if cls is None:
        raise CliError(f"model {name!r} ({MODELS[name]}) is not available in this version of hybridgait")
    return cls


def _fields(cls):
    return [f for f in dataclasses.fields(cls) if f.init]


def _parse_bool(text):
    low = text.lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _param_parser(cls, name):
    p = _Parser(prog=f"hybridgait ... {name}", add_help=False)
    for f in _fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else None
        kind = {bool: _parse_bool, int: int, str: str}.get(type(default), float)
        p.add_argument(f"--{f.name}", type=kind, default=None, metavar=type(default).__name__.upper())
    return p


def build_model(name, extra):
    """The model ``name`` with parameters from ``--param value`` options in ``extra``."""
    cls = _model_class(name)
    if extra and not extra[0].startswith("--"):
        raise CliError(f"unexpected argument {extra[0]!r}")
    valid = {f"--{f.name}" for f in _fields(cls)}
    for a in extra:
        key = a.split("=", 1)[0]
        if key.startswith("--") and key not in valid:
            raise CliError(f"unknown option {key} for {name}; its parameters are "
                           + ", ".join(f"--{f.name}" for f in _fields(cls)))
    ns = _param_parser(cls, name).parse_args(extra)
    params = {k: v for k, v in vars(ns).items() if v is not None}
    return cls(**params)


def _controller(model):
    """The default closed-loop controller of an actuated model (None if passive)."""
    if type(model).__name__ == "Biped7":
        from .control import TwistingWalkingController

        return TwistingWalkingController(model)
    return None


def _start_state(model, controller):
    if controller is not None and hasattr(controller, "start_state"):
        return controller.start_state()
    return model.default_guess()


# -- JSON helpers ------------------------------------------------------------------
def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _complex(m):
    m = complex(m)
    return {"re": _num(m.real), "im": _num(m.imag), "abs": _num(abs(m))}


def _model_json(name, model):
    return {"name": name, "class": type(model).__name__,
            "parameters": {k: (v if isinstance(v, (str, bool)) else _num(v))
                           for k, v in model.params.items()},
            "units": {"time": getattr(model, "time_unit", "s"),
                      "length": getattr(model, "length_unit", "m")}}


def _cycle_json(cycle):
    return {"success": bool(cycle.success), "message": cycle.message, "period": cycle.period,
            "state": dict(zip(cycle.state_names, map(_num, cycle.state))),
            "step_time": _num(cycle.step_time), "step_length": _num(cycle.step_length),
            "speed": _num(cycle.speed), "multipliers": [_complex(m) for m in cycle.multipliers],
            "stable": bool(cycle.stable), "iterations": cycle.iterations,
            "residual": _num(cycle.residual)}


def _budget_json(b):
    """The energy budget (hybridgait.analysis.energy_budget) of a walk, for --json."""
    keys = ("distance", "kinetic_change", "gravity_work", "impact_loss", "actuator_work",
            "actuator_positive_work", "actuator_negative_work", "external_work", "residual",
            "weight", "cost_of_transport")
    return {"unit": b.energy_unit, "footfalls": b.footfalls, **{k: _num(getattr(b, k)) for k in keys}}


def _emit(args, payload, text):
    if args.json:
        print(json.dumps(payload, indent=1, allow_nan=False))
    else:
        print(text)


def _tolerances(args):
    from .hybrid import Tolerances

    kw = {}
    if args.rtol is not None:
        kw.update(rtol=args.rtol, atol=args.rtol / 10)
    if args.newton is not None:
        kw["newton"] = args.newton
    try:
        return Tolerances(**kw)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _check_out(path, allowed, option):
    from pathlib import Path

    if path is not None and Path(path).suffix.lower() not in allowed:
        raise CliError(f"{option} must end in one of {', '.join(allowed)}, got {path!r}")
    if path is not None and not Path(path).resolve().parent.is_dir():
        raise CliError(f"{option}: the directory of {path!r} does not exist")
    if path is not None and Path(path).suffix.lower() in (".h5", ".hdf5"):
        from .io import _h5py

        try:  # before the computation, not after it
            _h5py()
        except ImportError as exc:
            raise CliError(str(exc)) from None


#: Extensions of ``--save`` / ``--out`` that :func:`hybridgait.save` writes.
_RESULT_SUFFIXES = (".json", ".npz", ".h5", ".hdf5")


def _figure_suffixes():
    return (".png", ".pdf", ".svg", ".jpg")


# -- commands ------------------------------------------------------------------------
def cmd_models(args, extra):
    if extra:
        raise CliError(f"unexpected argument {extra[0]!r}")
    import hybridgait

    out = {}
    for name, clsname in MODELS.items():
        cls = getattr(hybridgait, clsname, None)
        if cls is None:
            out[name] = None
            continue
        units = PARAM_UNITS.get(clsname, {})
        fields = list(_fields(cls))
        out[name] = {"class": clsname, "parameters": {
            f.name: (f.default if isinstance(f.default, (str, bool)) else _num(f.default))
            for f in fields}, "units": {f.name: units.get(f.name) for f in fields}}
    lines = []
    for name, info in out.items():
        if info is None:
            lines.append(f"{name:9s} (not available in this version)")
            continue
        ps = ", ".join(f"--{k} {'inf' if v is None else v}{_unit_label(info['units'][k])}"
                       for k, v in info["parameters"].items())
        lines.append(f"{name:9s} {info['class']}: {ps}")
    _emit(args, out, "\n".join(lines))
    return 0


def cmd_cycle(args, extra):
    import hybridgait as hg

    _check_out(args.save, _RESULT_SUFFIXES, "--save")
    _check_out(args.plot, _figure_suffixes(), "--plot")
    model = build_model(args.model, extra)
    ctrl = _controller(model)
    tol = _tolerances(args)
    cycle = hg.find_limit_cycle(model, _start_state(model, ctrl), period=args.period, tol=tol,
                                controller=ctrl, backend=args.backend)
    if args.save:
        hg.save(cycle, args.save)
    if args.plot and cycle.success and ctrl is None:
        from .plotting.files import save_cycle_figure

        save_cycle_figure(cycle, args.plot)
    payload = {"model": _model_json(args.model, model), "cycle": _cycle_json(cycle)}
    text = repr(cycle)
    if cycle.success:
        from .analysis.energetics import energy_budget

        try:
            budget = energy_budget(cycle, controller=ctrl, tol=tol, backend=args.backend)
        except ValueError as exc:  # one period from the cycle's state did not complete
            payload["energy"] = {"error": str(exc)}
            text += f"\nno energy budget: {exc}"
        else:
            payload["energy"] = _budget_json(budget)
            text += f"\ncost of transport {budget.cost_of_transport:.6g} (impact loss per period " \
                    f"{budget.impact_loss:.6g} {budget.energy_unit})"
    wrote = [args.save] + ([args.plot] if args.plot and cycle.success and ctrl is None else [])
    _emit(args, payload, text + "".join(f"\nwrote {f}" for f in wrote if f))
    return 0 if cycle.success else 1


def cmd_simulate(args, extra):
    import hybridgait as hg

    _check_out(args.save, _RESULT_SUFFIXES, "--save")
    _check_out(args.plot, _figure_suffixes(), "--plot")
    _check_out(args.animate, (".gif", ".mp4"), "--animate")
    if args.steps < 1:
        raise CliError(f"--steps must be >= 1, got {args.steps}")
    model = build_model(args.model, extra)
    ctrl = _controller(model)
    x0 = _start_state(model, ctrl)
    if args.start == "cycle":
        cycle = hg.find_limit_cycle(model, x0, tol=_tolerances(args), controller=ctrl)
        if not cycle.success:
            print(f"hybridgait: error: no cycle to start from: {cycle.message}", file=sys.stderr)
            return 1
        x0 = cycle.state
    if args.x0 is not None:
        try:
            x0 = [float(v) for v in args.x0.split(",")]
        except ValueError:
            raise CliError(f"--x0 must be comma-separated numbers, got {args.x0!r}") from None
    from ._progress import progress_bar
    from .hybrid.simulate import check_state

    x0 = check_state(model, x0)

    # One step at a time, so a long walk shows progress; each step continues the last.
    parts = []
    t0, x = 0.0, x0
    with progress_bar(total=args.steps, desc="simulate", unit="step",
                      enabled=not args.no_progress) as bar:
        for _ in range(args.steps):
            max_step = args.max_step if args.max_step is not None else (model.max_step_time / 2000)
            traj = hg.simulate(model, x, steps=1, t0=t0, tol=_tolerances(args), controller=ctrl,
                               max_step=max_step)
            parts.append(traj)
            bar.update()
            if not traj.success:
                break
            t0, x = traj.t[-1], traj.heel_strikes[-1].state_plus
    traj = _join(parts, model)
    if args.save:
        hg.save(traj, args.save)
    if args.plot:
        from .plotting.files import save_trajectory_figure

        save_trajectory_figure(traj, args.plot, time_unit=getattr(model, "time_unit", "s"))
    if args.animate:
        from .plotting.files import save_trajectory_animation

        save_trajectory_animation(model, traj, args.animate, fps=args.fps, speed=args.speed)
    strikes = traj.heel_strikes
    from .analysis.energetics import energy_budget

    budget = energy_budget(traj)
    payload = {"model": _model_json(args.model, model), "status": traj.status,
               "message": traj.message, "steps": traj.steps, "t_end": _num(traj.t[-1]),
               "heel_strikes": [_num(i.t) for i in strikes],
               "step_lengths": [_num(model.step_length(i.state_minus)) for i in traj.footfalls],
               "final_state": dict(zip(traj.state_names, map(_num, traj.x[-1]))),
               "energy": _budget_json(budget),
               "files": {k: v for k, v in (("save", args.save), ("plot", args.plot),
                                            ("animate", args.animate)) if v}}
    text = repr(traj) + f"\n{budget!r}" + "".join(f"\nwrote {v}" for v in payload["files"].values())
    _emit(args, payload, text)
    return 0 if traj.success else 1


def _join(parts, model):
    """One trajectory from consecutive one-step pieces."""
    import numpy as np

    from .hybrid import Trajectory

    first, last = parts[0], parts[-1]
    t = np.concatenate([p.t if i == 0 else p.t[1:] for i, p in enumerate(parts)])
    x = np.concatenate([p.x if i == 0 else p.x[1:] for i, p in enumerate(parts)])
    ph = np.concatenate([p.phase if i == 0 else p.phase[1:] for i, p in enumerate(parts)])
    impacts = []
    for k, p in enumerate(parts):
        impacts += [dataclasses.replace(i, step=k) for i in p.impacts]
    signals = {}
    if all(p.signals for p in parts):
        for key in first.signals:
            vals = [np.asarray(p.signals[key]) for p in parts]
            signals[key] = np.concatenate([v if i == 0 else v[1:] for i, v in enumerate(vals)])
    steps = sum(p.steps for p in parts)
    message = last.message if not last.success else f"{steps} step(s) completed"
    return Trajectory(t, x, ph, first.phase_names, first.state_names, tuple(impacts), last.status,
                      message, steps, sum(p.nfev for p in parts), signals, model)


def cmd_continue(args, extra):
    import hybridgait as hg
    from .analysis import continue_cycles

    _check_out(args.save, _RESULT_SUFFIXES, "--save")
    _check_out(args.plot, _figure_suffixes(), "--plot")
    model = build_model(args.model, extra)
    ctrl = _controller(model)
    names = [f.name for f in _fields(type(model))]
    if ctrl is not None:
        # The closed loop: gait and law parameters of the controller, or the plant's.
        names = list(ctrl.OUTPUT_PARAMETERS) + list(ctrl.law_parameters()) + names
    if args.param not in names:
        raise CliError(f"--param must be a parameter of {args.model}"
                       + (" or of its controller" if ctrl is not None else "")
                       + f": {', '.join(names)}; got {args.param!r}")
    tol = _tolerances(args)
    if ctrl is None:
        start = hg.find_limit_cycle(model, period=args.period, tol=tol, backend=args.backend)
    else:
        from .analysis import closed_loop_guess

        x0 = closed_loop_guess(model, ctrl, tol=tol, backend=args.backend)
        start = hg.find_limit_cycle(model, x0, period=args.period, tol=tol, controller=ctrl,
                                    backend=args.backend)
    if not start.success:
        print(f"hybridgait: error: no cycle at the start value: {start.message}", file=sys.stderr)
        return 1
    try:
        branch = continue_cycles(model, args.param, start=start, stop=args.to, step=args.step,
                                 max_points=args.max_points, tol=tol, method=args.method,
                                 progress=not args.no_progress, backend=args.backend, controller=ctrl)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.save:
        hg.save(branch, args.save)
    if args.plot:
        from .plotting.files import save_branch_figure

        save_branch_figure(branch, args.plot, measure=args.measure)
    payload = {"model": _model_json(args.model, model), "param": branch.param,
               "status": branch.status, "message": branch.message, "success": bool(branch.success),
               "points": [dict(value=_num(v), **{k: _cycle_json(c)[k] for k in
                                               ("step_time", "step_length", "speed", "stable")},
                               spectral_radius=_num(c.spectral_radius))
                          for v, c in zip(branch.values, branch.cycles)],
               "bifurcations": [{"kind": b.kind, "value": _num(b.value), "located": bool(b.located),
                                 "multipliers": [_complex(m) for m in b.cycle.multipliers]}
                                for b in branch.bifurcations]}
    text = repr(branch) + "".join(f"\nwrote {f}" for f in (args.save, args.plot) if f)
    _emit(args, payload, text)
    return 0 if branch.success else 1


def _grid(spec):
    import numpy as np

    name, sep, rng = spec.partition("=")
    parts = rng.split(":")
    if not sep or not name or len(parts) not in (1, 3):
        raise CliError(f"--grid must be NAME=START:STOP:NUM or NAME=V1,V2,..., got {spec!r}")
    try:
        if len(parts) == 3:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            return name, np.linspace(a, b, n)
        return name, np.array([float(v) for v in rng.split(",")])
    except ValueError:
        raise CliError(f"--grid must be NAME=START:STOP:NUM (NUM >= 1) or NAME=V1,V2,..., "
                       f"got {spec!r}") from None


def cmd_sweep(args, extra):
    import hybridgait as hg
    from .analysis import sweep

    _check_out(args.out, _RESULT_SUFFIXES + (".csv",), "--out")
    _check_out(args.plot, _figure_suffixes(), "--plot")
    if not args.grid or len(args.grid) > 2:
        raise CliError("give one or two --grid NAME=START:STOP:NUM options")
    model = build_model(args.model, extra)
    grids = dict(_grid(g) for g in args.grid)
    if len(grids) != len(args.grid):
        raise CliError("each --grid parameter may be given once")
    try:
        import pandas  # noqa: F401
    except ImportError:
        raise CliError("sweep needs pandas: pip install 'hybridgait[analysis]'") from None
    from concurrent.futures import ThreadPoolExecutor

    executor = ThreadPoolExecutor(1) if args.workers == 1 else None
    try:
        table = sweep(model, grids, period=args.period, tol=_tolerances(args), executor=executor,
                      max_workers=args.workers, progress=not args.no_progress, backend=args.backend,
                      controller=_controller(model), results_file=args.results_file,
                      energetics=args.energetics)
    except (ValueError, FileNotFoundError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if executor is not None:
            executor.shutdown()
    if args.out:
        if args.out.lower().endswith(".csv"):
            table.to_csv(args.out, index=False)
        else:
            hg.save(table, args.out)
    if args.plot:
        from .plotting.files import save_sweep_figure

        save_sweep_figure(table, list(grids), args.plot)
    rows = json.loads(table.to_json(orient="records"))
    payload = {"model": _model_json(args.model, model), "params": list(grids), "rows": rows}
    n_ok = int(table["exists"].sum())
    text = (f"{len(table)} grid points, {n_ok} with a cycle, {int(table['stable'].sum())} stable"
            + (f"\nwrote {args.out}" if args.out else "") + (f"\nwrote {args.plot}" if args.plot else ""))
    if not args.json and not args.out:
        text = table.to_string(max_rows=40) + "\n" + text
    _emit(args, payload, text)
    return 0 if n_ok else 1  # no grid point with a cycle: a failed computation


def cmd_terrain(args, extra):
    import hybridgait as hg
    from .analysis.terrain import first_passage, gait_sensitivity

    _check_out(args.save, _RESULT_SUFFIXES, "--save")
    if args.chain is not None and args.chain < 2:
        raise CliError(f"--chain must be a number of ramps (floor steps) >= 2, got {args.chain}")
    if args.chain is None and (args.radius is not None or args.interpolation is not None
                               or args.refine is not None):
        raise CliError("--radius, --refine and --interpolation set the Markov chain: give --chain RAMPS too")
    if args.radius is not None and not (math.isfinite(args.radius) and args.radius > 0):
        raise CliError(f"--radius must be a number > 0 (standard deviations), got {args.radius}")
    if args.refine is not None and args.refine < 0:
        raise CliError(f"--refine must be a number of rounds >= 0, got {args.refine}")
    what = "model length units of floor height" if args.floor_steps else "rad"
    if not (math.isfinite(args.sigma) and args.sigma > 0):
        raise CliError(f"--sigma must be a number > 0 ({what}), got {args.sigma}")
    both = args.height_sigma is not None  # slopes and floor steps at once
    if both and args.floor_steps:
        raise CliError("--height-sigma adds floor steps to the random slopes of --sigma; --floor-steps "
                       "makes --sigma the floor steps: give one of them")
    if both and not (math.isfinite(args.height_sigma) and args.height_sigma > 0):
        raise CliError(f"--height-sigma must be a number > 0 (model length units of floor height), "
                       f"got {args.height_sigma}")
    kind = "slopes_and_floor_steps" if both else "floor_steps" if args.floor_steps else "slopes"
    model = build_model(args.model, extra)
    if not getattr(model, "slope_angles", ()):
        raise CliError(f"terrain needs a passive slope walker, not {args.model!r}")
    tol = _tolerances(args)
    cycle = hg.find_limit_cycle(model, _start_state(model, None), tol=tol, backend=args.backend)
    if not cycle.success:
        _emit(args, {"model": _model_json(args.model, model), "cycle": _cycle_json(cycle)},
              repr(cycle))
        return 1
    gsn = gs = gs_floor = gsn_floor = None
    if cycle.stable:
        gs = gait_sensitivity(model, cycle, tol=tol, backend=args.backend)
        gsn = gs.norm()
        try:  # Hobbelen and Wisse's floor height variations
            gs_floor = gait_sensitivity(model, cycle, disturbance="height", tol=tol, backend=args.backend)
            gsn_floor = gs_floor.norm()
        except ValueError:  # a perturbed floor step did not complete: no norm, the rest runs
            gs_floor = gsn_floor = None
    if args.chain is not None and not cycle.stable:
        raise CliError("--chain needs a stable gait (its mesh is whitened by the gait's linearization)")
    if args.chain is not None and (args.floor_steps or both) and gs_floor is None:
        raise CliError("--floor-steps --chain needs the gait's floor-height linearization (its mesh is "
                       "whitened by it), and a perturbed floor step did not complete")
    terrain = chain = None
    if args.chain is not None:  # Monte Carlo walks the chain's cells, for a comparison
        from .analysis.terrain import DiscreteHeights, DiscreteSlopes, DiscreteTerrain

        if both:
            terrain = DiscreteTerrain(DiscreteSlopes.gaussian(args.sigma, args.chain),
                                      DiscreteHeights.gaussian(args.height_sigma, args.chain))
        else:
            terrain = (DiscreteHeights if args.floor_steps else DiscreteSlopes).gaussian(args.sigma, args.chain)
    if terrain is not None:
        ground = {"terrain": terrain}
    elif both:
        ground = {"sigma": args.sigma, "height_sigma": args.height_sigma}
    else:
        ground = {"height_sigma": args.sigma} if args.floor_steps else {"sigma": args.sigma}
    fp = first_passage(model, cycle, **ground, walkers=args.walkers, max_steps=args.max_steps,
                       seed=args.seed, backend=args.backend, tol=tol)
    if terrain is not None:
        from .analysis.markov import markov_mfpt

        chain = markov_mfpt(model, cycle, terrain=terrain, radius=args.radius, refine=args.refine,
                            interpolation=args.interpolation or "barycentric", tol=tol,
                            backend=args.backend, progress=not args.no_progress)
    if args.save:
        hg.save({"cycle": cycle, "gait_sensitivity": gs, "gait_sensitivity_floor_height": gs_floor,
                 "first_passage": fp, "markov_chain": chain}, args.save)
    lo, hi = fp.mfpt_interval()
    payload = {"model": _model_json(args.model, model), "cycle": _cycle_json(cycle),
               "gait_sensitivity_norm": _num(gsn) if gsn is not None else None,
               "gait_sensitivity_norm_floor_height": _num(gsn_floor) if gsn_floor is not None else None,
               "first_passage": {"terrain": kind,
                                 "sigma": fp.sigma, "height_sigma": fp.height_sigma, "ramps": args.chain,
                                 "walkers": fp.walkers, "max_steps": fp.max_steps,
                                 "seed": fp.seed, "failures": fp.failures, "attempts": fp.attempts,
                                 "mfpt": _num(fp.mfpt), "interval_95": [_num(lo), _num(hi)],
                                 "no_failure": fp.failures == 0,  # then mfpt and the upper end are inf (null)
                                 "interrupted": fp.interrupted}}
    if chain is not None:
        payload["markov_chain"] = {"terrain": kind,
                                   "ramps": args.chain, "mfpt": _num(chain.mfpt),
                                   "metastable_mfpt": _num(chain.metastable_mfpt),
                                   "mesh_size": chain.mesh_size, "radius": chain.radius,
                                   "refinements": chain.refinements,
                                   "history": [{"points": h.points, "mfpt": _num(h.mfpt),
                                                "metastable_mfpt": _num(h.metastable_mfpt)}
                                               for h in chain.history],
                                   "interpolation": chain.interpolation, "complete": chain.complete,
                                   "leave_share": chain.leave_share, "maps": chain.maps,
                                   "solve_error": chain.solve_error}
    unit = getattr(model, "length_unit", "m")
    floor = f"{gsn_floor:.6g}" if gsn_floor is not None else "none (a perturbed step failed)"
    gsn_text = (f"{gsn:.6g} per rad of slope, {floor} per {unit} of floor height"
                if gsn is not None else "none (the gait is unstable)")
    _emit(args, payload, f"{cycle!r}\ngait sensitivity norm (step time, step length): {gsn_text}\n{fp!r}"
          + (f"\n{chain!r}" if chain is not None else "")
          + (f"\nwrote {args.save}" if args.save else ""))
    return 0


def cmd_show(args, extra):
    if extra:
        raise CliError(f"unexpected argument {extra[0]!r}")
    import hybridgait as hg

    try:
        obj, meta = hg.load(args.path, with_metadata=True)
    except FileNotFoundError as exc:
        raise CliError(str(exc)) from None
    payload = {"type": meta.get("type"), "header": meta, "repr": repr(obj)}
    _emit(args, payload, repr(obj))
    return 0


def _parser():
    p = _Parser(prog="hybridgait", description="Hybrid dynamics of bipedal walking.",
                epilog="Model parameters are options too (--gamma 0.05); "
                       "'hybridgait models' lists them.")
    from . import __version__

    p.add_argument("--version", action="version", version=f"hybridgait {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def common(sp, *, model=True):
        if model:
            sp.add_argument("model", help=f"one of {', '.join(MODELS)}")
        sp.add_argument("--json", action="store_true", help="machine-readable output on stdout")
        sp.add_argument("--rtol", type=float, default=None, help="integration tolerance (default 1e-11)")
        sp.add_argument("--newton", type=float, default=None, help="Newton tolerance (default 1e-9)")

    sp = sub.add_parser("models", help="list models and their parameters")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_models)

    def backend(sp):
        sp.add_argument("--backend", choices=("scipy", "fast"), default="scipy",
                        help="'fast': the compiled backend (needs the fast extra, numba)")

    sp = sub.add_parser("cycle", help="find a periodic gait and its multipliers")
    common(sp)
    backend(sp)
    sp.add_argument("--period", type=int, default=1, help="steps per cycle")
    sp.add_argument("--save", help="write the cycle (.json, .npz or .h5)")
    sp.add_argument("--plot", help="figure of the cycle (.png, .pdf, .svg)")
    sp.set_defaults(func=cmd_cycle)

    sp = sub.add_parser("simulate", help="walk some steps; plot, animate, save")
    common(sp)
    sp.add_argument("--steps", type=int, default=5)
    sp.add_argument("--start", choices=("guess", "cycle"), default="guess",
                    help="start from the model's default guess or from its limit cycle")
    sp.add_argument("--x0", help="start state, comma-separated in the model's state order")
    sp.add_argument("--max-step", type=float, default=None, dest="max_step",
                    help="largest integration step (default: fine enough for plots)")
    sp.add_argument("--animate", help="write an animation (.gif, or .mp4 with ffmpeg)")
    sp.add_argument("--fps", type=int, default=25)
    sp.add_argument("--speed", type=float, default=1.0, help="playback speed of the animation")
    sp.add_argument("--plot", help="time series figure (.png, .pdf, .svg)")
    sp.add_argument("--save", help="write the trajectory (.npz, .h5 or .json)")
    sp.add_argument("--no-progress", action="store_true", dest="no_progress")
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("continue", help="continue a gait in one parameter, detect bifurcations")
    common(sp)
    backend(sp)
    sp.add_argument("--param", required=True,
                    help="the parameter to vary (biped7: also the controller's, e.g. step_length, alpha, k2[3])")
    sp.add_argument("--to", type=float, required=True, help="value to continue to")
    sp.add_argument("--step", type=float, default=None, help="initial step")
    sp.add_argument("--max-points", type=int, default=200, dest="max_points")
    sp.add_argument("--method", choices=("pseudo-arclength", "natural"), default="pseudo-arclength")
    sp.add_argument("--period", type=int, default=1)
    sp.add_argument("--measure", choices=("step_time", "step_length", "speed"), default="step_time")
    sp.add_argument("--plot", help="bifurcation diagram (.png, .pdf, .svg)")
    sp.add_argument("--save", help="write the branch (.json, .npz or .h5)")
    sp.add_argument("--no-progress", action="store_true", dest="no_progress")
    sp.set_defaults(func=cmd_continue)

    sp = sub.add_parser("sweep", help="existence and stability over a 1-D or 2-D parameter grid")
    common(sp)
    backend(sp)
    sp.add_argument("--grid", action="append", metavar="NAME=START:STOP:NUM",
                    help="a swept parameter (once or twice)")
    sp.add_argument("--period", type=int, default=1)
    sp.add_argument("--workers", type=int, default=1, help="processes (1: in this process)")
    sp.add_argument("--out", help="write the table (.json, .npz, .h5 or .csv)")
    sp.add_argument("--plot", help="stability map (2-D) or step time (1-D) figure")
    sp.add_argument("--results-file", dest="results_file",
                    help="JSON-lines file of finished grid lines: a rerun resumes from it")
    sp.add_argument("--energetics", action="store_true",
                    help="add each gait's cost of transport, impact loss and joint work")
    sp.add_argument("--no-progress", action="store_true", dest="no_progress")
    sp.set_defaults(func=cmd_sweep)

    sp = sub.add_parser("terrain", help="falls on random slopes or floor steps: mean first-passage time")
    common(sp)
    backend(sp)
    sp.add_argument("--sigma", type=float, required=True,
                    help="standard deviation of each step's slope, rad (of its floor step, model "
                         "length units, with --floor-steps)")
    sp.add_argument("--floor-steps", action="store_true", dest="floor_steps",
                    help="random floor steps on the nominal slope instead of random slopes (--chain: "
                         "RAMPS equal-probability floor steps)")
    sp.add_argument("--height-sigma", type=float, default=None, dest="height_sigma", metavar="H",
                    help="add random floor steps of standard deviation H (model length units) to the "
                         "random slopes, independent of them (--chain: RAMPS ramps x RAMPS floor steps, "
                         "a DiscreteTerrain)")
    sp.add_argument("--walkers", type=int, default=100, help="walks (default 100)")
    sp.add_argument("--max-steps", type=int, default=1000, dest="max_steps",
                    help="steps after which a walk counts as surviving (default 1000)")
    sp.add_argument("--seed", type=int, default=0, help="walk i draws from the stream (seed, i) (default 0)")
    sp.add_argument("--chain", type=int, metavar="RAMPS",
                    help="walk RAMPS (>= 2) equal-probability ramps (floor steps, with "
                         "--floor-steps) of the normal distribution "
                         "of SIGMA instead of Gaussian slopes, and add the Markov-chain MFPT of "
                         "Byl and Tedrake on them (reachable-set mesh)")
    sp.add_argument("--radius", type=float, default=None,
                    help="--chain base mesh spacing in linear stationary standard deviations "
                         "(default 0.5, 0.05 on a 1-D section)")
    sp.add_argument("--refine", type=int, default=None, metavar="ROUNDS",
                    help="--chain rounds of goal-oriented mesh refinement (default 10; 0: a "
                         "uniform mesh at --radius)")
    sp.add_argument("--interpolation", choices=("barycentric", "nearest"), default=None,
                    help="--chain transition weights (default barycentric)")
    sp.add_argument("--no-progress", action="store_true", dest="no_progress",
                    help="no progress bar for --chain")
    sp.add_argument("--save", help="write the cycle, gait sensitivity, first passage and chain, "
                                   "a dict (.json, .npz or .h5)")
    sp.set_defaults(func=cmd_terrain)

    sp = sub.add_parser("show", help="print a saved result")
    sp.add_argument("path")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_show)
    return p


def main(argv=None) -> int:
    """Entry point of the ``hybridgait`` script; returns the exit code."""
    if argv is None:
        # The command line writes figures and animations only: no display needed
        # (a user's MPLBACKEND wins; an in-process call keeps its own backend).
        os.environ.setdefault("MPLBACKEND", "Agg")
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser()
    try:
        args, extra = parser.parse_known_args(argv)
        if getattr(args, "command", None) is None:
            parser.print_help()
            return 2
        return int(args.func(args, extra))
    except CliError as exc:
        print(f"hybridgait: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, FileNotFoundError, ImportError) as exc:
        # Invalid parameters (the models validate them) and unreadable files.
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"hybridgait: error: {msg}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # stdout closed early (``hybridgait ... --json | head``): not an error of ours.

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("hybridgait: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
