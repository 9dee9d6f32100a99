"""Parameter studies over one or two parameters, on any ``concurrent.futures.Executor``.

A grid is cut into *lines*: for a 1-D sweep, the values below and above the start
value (two lines, each walked away from the start); for a 2-D sweep ``{p: a, q: b}``,
first the *spine* along ``p`` at the start value of ``q`` (two lines), then one line
along ``q`` for every value of ``p``, seeded by the spine's cycle there.  Within a
line each point's Newton starts from the previous point's cycle ("continuing from
neighbours"); a point where no cycle is found restarts the next one from the last
good cycle.  A line is the unit of work: its result depends only on its seed, never
on which worker ran it or how many there are, so every executor gives identical
tables.  With ``continuation=False`` every point is its own task, started from
``model.default_guess()``.

With a ``controller`` (the 7-link biped's closed loop) a swept name is a gait parameter
of the controller, a parameter of its law (``alpha``, ``k2[5]``, ...) or a parameter of the
plant, as in :func:`~hybridgait.analysis.continue_cycles`: the controller at a grid
point is ``controller.with_plant(plant).with_outputs(...).with_law_params(...)`` (an
exact-model controller follows the plant, one with its own model keeps it), and a
point without a neighbour's cycle starts from :func:`closed_loop_guess`.

Every grid point gets a row, failures included (``exists=False`` and the reason in
``message``).  With ``results_file`` the rows of each finished line are appended as
JSON lines; a restarted sweep reads them and runs only the lines still missing.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from ..hybrid.model import DomainError, InvalidStateError
from ..hybrid.tolerances import resolve_tol
from .params import check_changeable, check_param, closed_loop_param, system_at
from .energetics import check_energy_hooks, energy_budget, period_trajectory
from .limit_cycle import check_period, find_limit_cycle
from .step_map import step_map

__all__ = ["sweep", "default_executor", "closed_loop_guess"]

#: Step maps from the controller's rest pose before Newton (:func:`closed_loop_guess`).
CLOSED_LOOP_WARM_STEPS = 3


def closed_loop_guess(model, controller, *, tol=None, backend="scipy", steps=CLOSED_LOOP_WARM_STEPS):
    """A start-of-step state near the closed loop's gait: ``steps`` step maps from the
    controller's rest pose (``controller.start_state()``), the way the biped's examples
    seed Newton (the loop is strongly contracting, so a few steps land near the cycle).
    Returns the last state reached (the rest pose if the first step fails)."""
    x = controller.start_state()
    for _ in range(steps):
        r = step_map(model, x, controller=controller, tol=tol, backend=backend)
        if not r.success:
            break
        x = r.state
    return x


def default_executor(max_workers=None):
    """A process pool (2 workers unless told otherwise)."""
    return ProcessPoolExecutor(max_workers=max_workers or 2)


def fresh_copy(model):
    """A copy of ``model`` without its cached hybrid system (closures, not picklable):
    what is shipped to worker processes."""
    return dataclasses.replace(model) if dataclasses.is_dataclass(model) else model


def _row(model, names, values, cycle, names_state, d):
    row = dict(zip(names, map(float, values)))
    ok = bool(cycle is not None and cycle.success)
    row.update(exists=ok, stable=bool(ok and cycle.stable),
               status="stable" if ok and cycle.stable else ("unstable" if ok else "no_cycle"),
               message="" if cycle is None else cycle.message)
    for k in ("step_time", "step_length", "speed", "spectral_radius"):
        # A measure named like a swept parameter (the closed loop's commanded
        # ``step_length``) gets a suffix: the parameter columns stay the grid's values.
        row[f"{k}_cycle" if k in names else k] = float(getattr(cycle, k)) if ok else float("nan")
    for i, n in enumerate(names_state):
        row[n] = float(cycle.state[i]) if ok else float("nan")
    for i in range(d):
        mu = complex(cycle.multipliers[i]) if ok and i < len(cycle.multipliers) else complex("nan")
        row[f"mult{i}_re"], row[f"mult{i}_im"] = mu.real, mu.imag
    return row


#: The columns ``sweep(..., energetics=True)`` adds (:class:`~hybridgait.analysis.EnergyBudget`
#: fields over one period of the gait).
ENERGY_COLUMNS = ("cost_of_transport", "impact_loss", "actuator_work", "actuator_positive_work")


def _energy_columns(model, cycle, controller, tol, backend):
    """The :data:`ENERGY_COLUMNS` of one grid point (NaN without a gait, or if one
    period from the converged state does not complete)."""
    out = dict.fromkeys(ENERGY_COLUMNS, float("nan"))
    if cycle is not None and cycle.success:
        traj = period_trajectory(model, cycle, controller=controller, tol=tol, backend=backend)
        if traj.success:
            b = energy_budget(traj)
            out.update({k: float(getattr(b, k)) for k in ENERGY_COLUMNS})
    return out


def _run_line(model, names, points, seed, period, tol, setter=None, backend="scipy", controller=None,
              kinds=None, energetics=False):
    """Rows of one line: ``points`` a list of parameter tuples, walked in order."""
    rows, guess = [], seed
    names_state = tuple(model.state_names)
    sec = model.hybrid_system(controller=controller).section
    d = sec.dim
    last = None
    for vals in points:
        try:
            # The model's (and controller's) checks: an invalid parameter combination, a
            # closed loop the plant cannot walk (unequal legs, a step out of reach).
            m, ctrl = system_at(model, controller, names, kinds, vals, setter)
            sec_m = m.hybrid_system(controller=ctrl).section
            # A neighbour's cycle is carried over on the section, not as a full state: the
            # section constraint can depend on the swept parameter (the rimless wheel's
            # th = alpha), and the neighbour's full state is then outside this model's domain.
            if guess is not None:
                g = sec_m.lift(sec.reduce(np.asarray(guess, float)))
            elif ctrl is None:
                g = m.default_guess()
            else:
                g = closed_loop_guess(m, ctrl, tol=tol, backend=backend)
        except ValueError as exc:
            rows.append(_row(model, names, vals, None, names_state, d) | {"message": f"invalid: {exc}"}
                        | (dict.fromkeys(ENERGY_COLUMNS, float("nan")) if energetics else {}))
            continue
        try:
            c = find_limit_cycle(m, g, period=period, tol=tol, backend=backend, controller=ctrl)
        except (InvalidStateError, DomainError) as exc:  # a guess outside the state domain
            rows.append(_row(model, names, vals, None, names_state, d) | {"message": f"invalid: {exc}"}
                        | (dict.fromkeys(ENERGY_COLUMNS, float("nan")) if energetics else {}))
            continue
        rows.append(_row(m, names, vals, c, names_state, d)
                    | (_energy_columns(m, c, ctrl, tol, backend) if energetics else {}))
        if c.success:
            guess, last = c.state, c.state
        else:
            guess = last if last is not None else seed
    return rows


def _read_results(path):
    """The study header, the finished lines and the repaired text of a results file,
    ``(study, {key: rows}, text)`` (``study`` None in a file without one, written by an
    earlier version; ``text`` None when the file needs no repair).

    A run killed while appending leaves a partial last line (no final newline): it is
    dropped, and ``text`` is the file without it, for the caller to write once the
    file has been accepted (so that the next record starts on a line of its own).  A
    file whose every line is not a record, a partial one included, is not a results
    file: an error, not a silent skip.
    """
    text = path.read_text()
    complete = text
    if text and not text.endswith("\n"):
        head, _, tail = text.rpartition("\n")
        try:
            json.loads(tail)
            complete = text + "\n"
        except json.JSONDecodeError:
            if not head.strip():  # nothing but one line that is not a record
                raise ValueError(f"results_file {str(path)!r}: line 1 is not a sweep record; remove "
                                 "it or start a new file") from None
            complete = head + "\n"
    study, done = None, {}
    for i, line in enumerate(complete.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if "study" in rec and study is None and not done:
                study = rec["study"]
                continue
            done[rec["key"]] = rec["rows"]
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"results_file {str(path)!r}: line {i} is not a sweep record ({exc}); "
                             "remove it or start a new file") from None
    return study, done, (complete if complete != text else None)


_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")

#: The layout of the study header; a header of another layout is not compared (a
#: resume from it warns, as from a file without one).
STUDY_VERSION = 2


def _describe(obj, depth=0, seen=None):
    """A canonical, JSON-able description of what a study was computed with: numbers and
    arrays as :func:`hybridgait.io.to_tree` writes them (numpy scalars as numbers, full
    precision, NaN and infinities tagged); mappings with
    sorted keys; dataclasses by type and fields; ``functools.partial`` by function and
    arguments; bound methods by function and instance; functions by module and name;
    other objects by type and public attributes, or, where those say nothing (no
    public state, too deep, a cycle), by their repr without addresses.  Equal objects
    get equal descriptions whatever their reprs (``np.float64(0.4)`` and ``0.4``)."""
    import functools

    from ..io import to_tree

    if obj is None or isinstance(obj, (bool, str, int, float, complex, np.generic, np.ndarray)):
        try:  # numbers and arrays as a saved file holds them (NaN tagged, so equal to itself)
            return to_tree(obj)
        except TypeError:  # an object array
            return {"repr": _ADDRESS.sub("", repr(obj))}
    seen = set() if seen is None else seen
    if depth > 12 or id(obj) in seen:
        return {"repr": _ADDRESS.sub("", repr(obj))}
    seen = seen | {id(obj)}

    def sub(v):
        return _describe(v, depth + 1, seen)

    if isinstance(obj, (list, tuple)):
        return [sub(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return {"set": sorted((sub(v) for v in obj), key=json.dumps)}
    if isinstance(obj, dict):
        return {str(k): sub(obj[k]) for k in sorted(obj, key=str)}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"type": type(obj).__qualname__,
                **{f.name: sub(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}}
    if isinstance(obj, functools.partial):
        return {"partial": sub(obj.func), "args": sub(obj.args), "keywords": sub(obj.keywords)}
    if hasattr(obj, "__self__") and hasattr(obj, "__func__"):  # a bound method
        return {"method": sub(obj.__func__), "of": sub(obj.__self__)}
    if isinstance(obj, type) or (callable(obj) and hasattr(obj, "__qualname__") and hasattr(obj, "__code__")):
        return {"function": f"{obj.__module__}.{obj.__qualname__}"}
    public = {k: v for k, v in vars(obj).items() if not k.startswith("_")} if hasattr(obj, "__dict__") else {}
    if not public:
        text = repr(obj)
        if _ADDRESS.search(text):  # the default repr: says nothing about the object's state
            return {"type": type(obj).__qualname__, "unidentified": True}
        return {"type": type(obj).__qualname__, "repr": text}
    return {"type": type(obj).__qualname__, **{k: sub(public[k]) for k in sorted(public)}}


def _study(model, names, period, tol, setter, controller, continuation, energetics, seed):
    """What the rows of a results file depend on besides their lines' keys and grid
    values: the file's header, checked when a sweep resumes from it.  The backend is
    left out (both give the same numbers to the integration tolerance), and so are
    the grids (each line is checked against its points)."""
    return json.loads(json.dumps({
        "version": STUDY_VERSION, "model": _describe(model), "params": list(names), "period": int(period), "tol": _describe(tol),
        "setter": _describe(setter), "controller": _describe(controller),
        "continuation": bool(continuation), "energetics": bool(energetics),
        "seed": None if seed is None else [float(v) for v in seed]}))


def _unidentified(description) -> bool:
    """A function that its module and name do not identify (a lambda, a local function),
    or an object whose description says nothing of its state (no public attributes and
    the default repr)."""
    text = json.dumps(description)
    return "<lambda>" in text or "<locals>" in text or '"unidentified": true' in text


def _check_study(path, stored, study):
    """Refuse to resume from a file whose header is another study's."""
    diff = [k for k in study if k != "seed" and stored.get(k) != study[k]]
    a, b = stored.get("seed"), study["seed"]
    if (a is None) != (b is None) or (a is not None and not (
            len(a) == len(b) and np.allclose(a, b, rtol=1e-6, atol=1e-9))):
        diff.append("seed")
    if diff:
        k = diff[0]
        raise ValueError(f"results_file {str(path)!r} was written by another sweep: its "
                         f"{', '.join(diff)} differ (the file has {k}={stored.get(k)!r}, this sweep "
                         f"{k}={study[k]!r}); use a new file for this study")
    if _unidentified(study["setter"]) or _unidentified(study["controller"]):
        import warnings

        warnings.warn(f"results_file {str(path)!r}: the setter or the controller's law is a lambda, a "
                      "local function or an object without public state, which cannot be told from "
                      "another of its kind; it is taken to be the one the file was written with",
                      stacklevel=4)


def _check_record(path, key, rows, names, points, energetics=False):
    """A stored line must hold exactly this task's grid points: lines are keyed by their
    place in the grid, and a file written by another sweep would mix two studies (also
    one with and one without the energy columns)."""
    stored = [tuple(r[n] for n in names) if all(n in r for n in names) else None for r in rows]
    if stored != [tuple(float(v) for v in p) for p in points]:
        raise ValueError(f"results_file {str(path)!r} holds line {key!r} of another sweep "
                         f"(parameters {names} at other values); use a new file for this grid")
    if any(all(c in r for c in ENERGY_COLUMNS) != bool(energetics) for r in rows):
        raise ValueError(f"results_file {str(path)!r} was written with energetics={not energetics}; "
                         f"this sweep has energetics={bool(energetics)}: use a new file")


def _check_grid_values(model, controller, names, kinds, grids, setter):
    """``ValueError`` for a grid value outside its parameter's range: valid with none of
    the other axis' values (with the base model's, on a 1-D grid).  A combination of
    two values the model refuses stays a grid point without a gait (an "invalid" row)."""
    def error(vals):
        try:
            system_at(model, controller, names, kinds, vals, setter)
        except ValueError as exc:
            return exc
        return None

    for i, n in enumerate(names):
        others = np.unique(grids[1 - i]) if len(names) == 2 else [None]
        for value in np.unique(grids[i]):
            exc = None
            for w in others:
                vals = (float(value),) if w is None else tuple(
                    float(value) if k == i else float(w) for k in range(2))
                exc = error(vals)
                if exc is None:
                    break
            if exc is not None:
                raise ValueError(f"params[{n!r}] holds {float(value)!r}, outside the range of "
                                 f"{n}: {exc}") from None


def _split(values, v0):
    """Indices walked downward and upward from the value nearest ``v0``."""
    i0 = int(np.argmin(np.abs(np.asarray(values) - v0)))
    return list(range(i0, -1, -1)), list(range(i0 + 1, len(values)))


def sweep(model, params, *, start=None, period=1, continuation=True, executor=None, max_workers=None,
          results_file=None, progress=True, tol=None, setter=None, backend="scipy", controller=None,
          energetics=False):
    """Existence, stability and gait measures of periodic gaits over a parameter grid.

    Parameters
    ----------
    model : walker model
        The base model (parameters not swept keep its values).
    params : dict
        One or two ``name -> values`` items; the grid is their outer product.
    start : LimitCycle or array_like, optional
        Seed at the base model (default: :func:`find_limit_cycle` from
        ``model.default_guess()``).
    period : int
    continuation : bool
        Continue from neighbours along lines (True) or solve each point from the
        default guess (False, fully parallel).
    executor : concurrent.futures.Executor, optional
        Any executor (a ``ProcessPoolExecutor``, a ``ThreadPoolExecutor``, a Dask
        ``distributed.Client(...).get_executor()``); default: a process pool of
        ``max_workers`` (2) that is shut down afterwards.
    max_workers : int, optional
    results_file : str or Path, optional
        JSON-lines file of finished lines; existing lines are read and skipped.
    progress : bool
        tqdm progress bar over grid points (silent if tqdm is missing).
    tol : Tolerances, optional
    setter : callable, optional
        ``setter(model, values) -> model`` for coupled parameters (picklable for
        process pools; see :func:`~hybridgait.analysis.set_params`).
    backend : {"scipy", "fast"}
        Passed to :func:`~hybridgait.find_limit_cycle`; with ``"fast"`` each worker
        loads the compiled kernels from the on-disk cache (see :mod:`hybridgait.fast`;
        for many plain step maps per task use :func:`hybridgait.fast.step_map_batch`).
    controller : TwistingWalkingController, optional
        Close the 7-link biped's loop: each swept name is then a gait parameter of the
        controller (``step_length``, ``hip_ratio``, ``foot_height``, ``target_offset``),
        a parameter of its law (``controller.law_parameters()``: ``alpha``, ``k2[5]``...)
        or a parameter
        of the plant (with ``setter`` if given), see the module
        docstring; ``start`` a cycle of the closed loop (default: Newton from
        :func:`closed_loop_guess`).  The controller is sent to the workers (it pickles
        with the library's laws; a law that is a local function needs a thread pool).
    energetics : bool
        Also the energy budget of each gait over one period
        (:func:`~hybridgait.analysis.energy_budget`, one more simulation per grid
        point): the columns :data:`ENERGY_COLUMNS`, ``cost_of_transport``,
        ``impact_loss``, ``actuator_work`` and ``actuator_positive_work`` (model energy
        units; NaN without a gait).

    Returns
    -------
    pandas.DataFrame
        One row per grid point, sorted by the parameters: the parameters, ``exists``,
        ``stable``, ``status`` (``"stable"``, ``"unstable"``, ``"no_cycle"``),
        ``message``, ``step_time``, ``step_length``, ``speed``, ``spectral_radius``,
        the cycle state and the multipliers (``mult{i}_re``, ``mult{i}_im``).  A measure
        named like a swept parameter is suffixed ``_cycle`` (sweeping the closed loop's
        commanded ``step_length`` gives the walked one as ``step_length_cycle``).
        ``attrs["params"]`` holds the swept names; ``attrs["interrupted"]`` is True when
        the user stopped the sweep (Ctrl-C): the table then holds the finished lines
        (and ``results_file``, if given, resumes the rest).
    """
    from .._optional import pandas
    from ..hybrid.simulate import check_model, check_options

    check_model(model)
    check_options(backend)
    pd = pandas("sweep")
    names, kinds, base, grids = _check_grid(model, controller, params, setter)
    _check_run_options(model, executor, max_workers, period, energetics)
    path = Path(results_file) if results_file is not None else None
    if path is not None and not path.parent.is_dir():
        raise FileNotFoundError(f"results_file {str(path)!r}: its directory does not exist")
    tol = resolve_tol(tol)
    seed = _seed(model, start, controller, period, tol, backend) if continuation else None
    two_stage = continuation and len(names) == 2
    stage1 = _first_stage(grids, base, seed, continuation)
    keys = set(stage1)
    if two_stage:
        keys |= {f"line{i}_{d}" for i in range(grids[0].size) for d in ("down", "up")}
    done, repaired = {}, None
    if path is not None:
        study = _study(model, names, period, tol, setter, controller, continuation, energetics, seed)
        done, repaired = _open_results(path, study, keys)

    total = int(np.prod([g.size for g in grids])) + (grids[0].size if two_stage else 0)
    line = (fresh_copy(model), names, period, tol, setter, backend, controller, kinds, energetics)
    own = executor is None
    runner = _Lines(default_executor(max_workers) if own else executor, line, done, path, total, progress,
                    repaired)
    try:
        runner.run(stage1)
        if two_stage:
            runner.run(_second_stage(model, names, grids, base, done))
    except KeyboardInterrupt:  # stopped by the user: the finished lines are the result
        runner.interrupted = True
        runner.cancel()
    finally:
        runner.close(own)
    return _table(pd, done, names, two_stage, runner.interrupted)


def _open_results(path, study, keys):
    """The finished lines of a results file, after checking its study header and that
    it holds only lines of this sweep (``keys``); a new (or empty) file gets the
    header.  Returns ``(done, repaired)``: the file's text with a partial last line
    cut, or None, which the line runner writes before its first record, so that a
    file refused by any check is left as it was.  A file without a header (an
    earlier version's) is resumed with a warning: what it was computed with cannot be
    checked."""
    stored, done, repaired = _read_results(path) if path.exists() else (None, {}, None)
    unchecked = None  # why the header cannot be compared with this sweep's
    if stored is not None and stored.get("version") != STUDY_VERSION:
        unchecked = (f"has a study header of another layout (version {stored.get('version')!r}, this "
                     f"one {STUDY_VERSION})")
    elif stored is None and done:
        unchecked = "has no study header (an earlier version wrote it)"
    elif stored is not None:
        _check_study(path, stored, study)
    foreign = sorted(set(done) - keys)
    if foreign:
        raise ValueError(f"results_file {str(path)!r} holds lines {foreign[:3]} that this sweep "
                         "does not have: it was written by another sweep (another grid, "
                         "continuation setting or dimension); use a new file for this grid")
    if unchecked:
        import warnings

        warnings.warn(f"results_file {str(path)!r} {unchecked}: only its grid values can be checked "
                      "against this sweep", stacklevel=3)
    elif stored is None:  # a new or empty file
        path.write_text(json.dumps({"study": study}) + "\n")
        repaired = None
    return done, repaired


def _check_grid(model, controller, params, setter):
    """``(names, kinds, base values, grids)`` of a sweep's ``params``, checked."""
    if not isinstance(params, dict) or not 1 <= len(params) <= 2:
        raise ValueError(f"params must be a dict of one or two name -> values items, got {params!r}")
    names = tuple(params)
    if controller is None:
        kinds, base = None, tuple(check_param(model, n, setter) for n in names)
    else:
        kinds, base = zip(*(closed_loop_param(model, controller, n, setter) for n in names))
    for i, n in enumerate(names):
        check_changeable(model, controller, n, None if kinds is None else kinds[i], base[i], setter)
    grids = []
    for n in names:
        try:
            v = np.asarray(params[n], float).ravel()
        except (TypeError, ValueError):
            v = np.array([np.nan])
        if v.size == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"params[{n!r}] must be a non-empty sequence of finite numbers, "
                             f"got {params[n]!r}")
        grids.append(v)
    _check_grid_values(model, controller, names, kinds, grids, setter)
    return names, kinds, base, grids


def _check_run_options(model, executor, max_workers, period, energetics):
    """Refuse a sweep's executor, worker count, period or energetics flag early."""
    if executor is not None and not isinstance(executor, Executor) and not hasattr(executor, "submit"):
        raise ValueError(f"executor must be a concurrent.futures.Executor, got {type(executor).__name__}")
    if max_workers is not None and not (isinstance(max_workers, (int, np.integer))
                                        and not isinstance(max_workers, bool) and max_workers >= 1):
        raise ValueError(f"max_workers must be an integer >= 1 or None, got {max_workers!r}")
    check_period(period)
    if not isinstance(energetics, (bool, np.bool_)):
        raise ValueError(f"energetics must be True or False, got {energetics!r}")
    if energetics:
        check_energy_hooks(model)


def _seed(model, start, controller, period, tol, backend):
    """The continuation's seed state at the base model, or None (no gait there)."""
    from ..hybrid.simulate import check_state

    if start is None:
        guess = None if controller is None else closed_loop_guess(model, controller, tol=tol, backend=backend)
        start = find_limit_cycle(model, guess, tol=tol, period=period, backend=backend,
                                 controller=controller)
    seed = getattr(start, "state", start)
    if seed is not None and not hasattr(start, "state"):
        seed = check_state(model, seed, "start")
    return None if seed is None or not np.all(np.isfinite(seed)) else np.asarray(seed, float)


def _first_stage(grids, base, seed, continuation):
    """The first stage's tasks ``key -> (points, seed)``: every point on its own without
    continuation; else the two lines of a 1-D sweep, or the spine of a 2-D one."""
    if not continuation:
        mesh = np.array(np.meshgrid(*grids, indexing="ij")).reshape(len(grids), -1).T
        return {f"p{i}": ([tuple(pt)], None) for i, pt in enumerate(mesh)}
    down, up = _split(grids[0], base[0])
    if len(grids) == 1:
        return {"down": ([(grids[0][i],) for i in down], seed),
                "up": ([(grids[0][i],) for i in up], seed)}
    b1 = base[1]
    return {"spine_down": ([(grids[0][i], b1) for i in down], seed),
            "spine_up": ([(grids[0][i], b1) for i in up], seed)}


def _second_stage(model, names, grids, base, done):
    """A 2-D sweep's lines along the second parameter, seeded by the spine's cycles."""
    spine = {}
    for key in ("spine_down", "spine_up"):
        for r in done[key]:
            spine[r[names[0]]] = r
    d1, u1 = _split(grids[1], base[1])
    stage = {}
    names_state = tuple(model.state_names)
    for i, a in enumerate(grids[0]):
        r = spine[float(a)]
        sd = np.array([r[n] for n in names_state]) if r["exists"] else None
        # The spine point itself is the first point of the downward line.
        stage[f"line{i}_down"] = ([(a, grids[1][j]) for j in d1], sd)
        stage[f"line{i}_up"] = ([(a, grids[1][j]) for j in u1], sd)
    return stage


class _Lines:
    """Runs a sweep's lines on an executor.

    ``line`` holds the arguments of :func:`_run_line` other than the points and seed:
    ``(model, names, period, tol, setter, backend, controller, kinds, energetics)``.
    The runner skips the lines already in ``done`` (read from ``path``), appends each
    finished line to ``path``, counts points on a progress bar, and can cancel what was
    submitted when the user stops the sweep."""

    def __init__(self, executor, line, done, path, total, progress, repaired=None):
        self.executor, self.line, self.done, self.path = executor, line, done, path
        self.repaired = repaired  # the file without a partial last line, written before appending
        self.pending = []  # every submitted task: cancelled if the user stops the sweep
        self.interrupted = False
        self.bar = None
        if progress:
            try:
                from tqdm.auto import tqdm

                self.bar = tqdm(total=total, desc="sweep", unit="pt")
            except ImportError:  # pragma: no cover - tqdm optional
                self.bar = None

    def _advance(self, n):
        if self.bar is not None:
            self.bar.update(n)

    def run(self, tasks):
        """Run ``tasks`` (``key -> (points, seed)``) and wait for all of them."""
        done, (model, names, period, tol, setter, backend, controller, kinds, energetics) = self.done, self.line
        futures = {}
        for key, (pts, sd) in tasks.items():
            if key in done:
                _check_record(self.path, key, done[key], names, pts, energetics)
                self._advance(len(done[key]))
                continue
            if not pts:
                done[key] = []
                continue
            fut = self.executor.submit(_run_line, model, names, pts, sd, period, tol, setter, backend,
                                       controller, kinds, energetics)
            futures[fut] = key
            self.pending.append(fut)
        for fut in as_completed(futures):
            key = futures[fut]
            rows = fut.result()
            done[key] = rows
            if self.path is not None:
                if self.repaired is not None:  # replaced whole, so an interrupt cannot truncate it
                    tmp = self.path.with_name(self.path.name + ".repair")
                    tmp.write_text(self.repaired)
                    os.replace(tmp, self.path)
                    self.repaired = None
                with self.path.open("a") as fh:
                    fh.write(json.dumps({"key": key, "rows": rows}) + "\n")
            self._advance(len(rows))

    def cancel(self):
        """Drop the lines not started (on any executor)."""
        for fut in self.pending:
            fut.cancel()

    def close(self, own):
        """Close the progress bar, and shut down the executor if the sweep made it."""
        if self.bar is not None:
            self.bar.close()
        if own:
            self.executor.shutdown(wait=not self.interrupted, cancel_futures=self.interrupted)


def _table(pd, done, names, two_stage, interrupted):
    """The sweep's table: every finished line's rows (a 2-D sweep's spine only when no
    line along the second parameter finished), sorted by the parameters."""
    keys = [k for k in done if not (two_stage and k.startswith("spine"))]
    if interrupted and two_stage and not any(k.startswith("line") for k in done):
        keys = list(done)  # only the spine finished: it is what there is
    rows = [r for k in keys for r in done[k]]
    columns = list(names) + ["exists", "stable", "status", "message"]
    df = (pd.DataFrame(rows).sort_values(list(names), kind="stable").reset_index(drop=True) if rows
          else pd.DataFrame(columns=columns))
    df.attrs["params"] = names
    df.attrs["interrupted"] = interrupted
    return df
