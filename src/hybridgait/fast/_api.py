"""Python side of the compiled backend: buffers in, library results out."""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from ..analysis.step_map import StepResult, map_length
from ..hybrid.simulate import _system, check_start_time, check_state, prepare_run, start_refusal, state_check
from ..hybrid.tolerances import DEFAULT_TOLERANCES, resolve_tol
from ..hybrid.trajectory import Impact, Trajectory
from ..models.base import check_finite
from ._registry import spec_for

_STATUS = ("completed", "fell", "no_impact", "invalid", "failed")
#: ``run_packed``'s header length and its status for a start state that failed the
#: compiled ``validate_state`` (``_driver.HEAD``, ``_driver.BAD_START``).
_HEAD, _BAD_START = 10, -1
_FAILED_MESSAGE = "integrator failed: Required step size is less than spacing between numbers."


def require():
    """Raise ``ImportError`` naming the extra when numba is missing."""
    try:
        import numba  # noqa: F401
    except ImportError:
        raise ImportError("backend='fast' needs numba, the optional extra 'fast': "
                          "pip install 'hybridgait[fast]' (or use backend='scipy')") from None


def _check_options(method, max_step, controller, disturbances):
    if method != "DOP853":
        raise ValueError(f"backend='fast' integrates with DOP853 only, got method={method!r}")
    if max_step != np.inf:
        raise ValueError(f"backend='fast' does not support max_step (got {max_step!r}); "
                         "use backend='scipy'")


#: Laws the compiled closed loop of the 7-link biped knows, by class name: their code
#: in the kernel and the names of their gains (see ``fast/kernels/biped7.py``).
_LAWS = {"FiniteTimeLaw": (0.0, "k1", "k2"), "TwistingLaw": (1.0, "r1", "r2"), "PDLaw": (2.0, "kp", "kd"),
         "SuperTwistingLaw": (3.0, "k1", "k2", "c")}


#: Forces the compiled biped applies at once (``fast/kernels/biped7.py``).
_MAX_ACTIVE_FORCES = 2


def _biped7_parameters(model, controller, windows) -> np.ndarray:
    """The kernel's parameter vector of the 7-link biped closed by ``controller``, with
    the external forces of each force window (``hybrid.forces.force_windows``)."""
    from ..models.biped7 import POINTS

    from ..control import laws
    from ..control.walking import TwistingWalkingController

    if not isinstance(controller, TwistingWalkingController):
        raise ValueError("backend='fast' compiles the 7-link biped closed by a "
                         f"TwistingWalkingController, got controller={controller!r}; use backend='scipy'")
    law = controller.law
    entry = _LAWS.get(type(law).__name__)
    if entry is None or type(law) is not getattr(laws, type(law).__name__):
        raise ValueError(f"backend='fast' compiles the laws {sorted(_LAWS)}, got {type(law).__name__}; "
                         "use backend='scipy'")
    code, *names = entry
    o = controller.outputs
    gains = [np.broadcast_to(np.asarray(getattr(law, g), float), (6,)) for g in names]
    gains += [np.zeros(6)] * (3 - len(gains))
    # The reference returns the commanded accelerations only for a stateless law with
    # the plant as controller model (``Biped7.hybrid_system``).
    exact = tuple(controller.controller_model.p) == tuple(model.p) and not controller.n_states
    return np.concatenate([
        model.p, controller.controller_model.p,
        [o.step_length, o.hip_ratio, o.foot_height, o.target_offset],
        [code, float(getattr(law, "alpha", 1.0)), float(law.smoothing)], *gains,
        [0.0 if model.impact == "pinned" else 1.0, float(model.friction), float(model.check_contact)],
        [float(exact)], [float(len(windows))],
        np.concatenate([_window_row(w, POINTS) for w in windows])])


def _window_row(w, points):
    if len(w.active) > _MAX_ACTIVE_FORCES:
        raise ValueError(f"backend='fast' applies at most {_MAX_ACTIVE_FORCES} external forces at "
                         f"once, {len(w.active)} overlap in [{w.t_lo:g}, {w.t_hi:g}) s; "
                         "use backend='scipy'")
    row = np.zeros(8)
    row[0], row[1] = w.t_hi, len(w.active)
    for k, f in enumerate(w.active):
        row[2 + 3 * k:5 + 3 * k] = (points.index(f.point), f.force[0], f.force[1])
    return row


@dataclass(frozen=True)
class _Bound:
    """A model bound to its compiled kernels, with what a single step map needs of the
    model computed once (``step_map_fast`` costs about as much as the compiled map)."""

    mod: object
    spec: object
    hs: object
    p: np.ndarray
    nf: int                      # the model's full layout (its state_names)
    ptab: np.ndarray = None      # phase table passed to the kernels (default: the module's)
    gtab: np.ndarray = None      # guard table
    controller: object = None    # the closed loop's controller (7-link biped), else None
    ph0: int = 0                 # index of the initial phase
    restrict: object = None      # its from_full (None: the full layout)
    limit: float = np.inf        # model.max_step_time
    validate: object = None      # model.validate_state (None if it has none)
    step_length: object = None   # model.step_length
    out_size: int = 0            # length of run_packed's output for one step
    check: int = 0               # 1: the kernels check the start state (validate compiled)
    nk: int = 0                  # the kernels' layout: nf, or the widest phase if wider
                                 # (the biped's law states); results are cropped to nf
    tolv: dict = field(default_factory=dict, compare=False)  # id(tol) -> (tol, t0, tolv)


#: (id(model), id(controller)) -> (model, controller, binding): an identity lookup in
#: front of ``_bind``'s lru_cache, whose key hashes every field of the model (a
#: microsecond on the kneed walker).
_BY_ID = {}


def bind(model, controller=None, disturbances=()) -> _Bound:
    """Load the kernels of ``model`` (closed by ``controller``, the 7-link biped's, with
    the external forces ``disturbances``) and check them against its hybrid system."""
    if disturbances:
        require()
        return _bind(model, controller, tuple(disturbances))
    key = (id(model), id(controller))
    e = _BY_ID.get(key)
    if e is not None and e[0] is model and e[1] is controller:
        return e[2]
    require()
    b = _bind(model, controller)
    if len(_BY_ID) >= 64:
        _BY_ID.clear()
    _BY_ID[key] = (model, controller, b)  # the entry keeps both alive: their ids are not reused
    return b


def _guard_table(hs, names):
    """``GTAB`` of a hybrid system: per phase and guard its direction, kind, whether it
    has an arming rule, the target phase, whether its transition ends a step and
    whether it is a footfall (``Transition.footfall``)."""
    kinds = {"transition": 0, "fall": 1, "invalid": 2}
    width = max(len(hs.phases[ph].guards) for ph in names)
    tab = np.zeros((len(names), 6, width), dtype=np.int64)
    for a, ph in enumerate(names):
        for i, g in enumerate(hs.phases[ph].guards):
            tab[a, 0, i] = g.direction
            tab[a, 1, i] = kinds[g.kind]
            tab[a, 2, i] = g.armed is not None
            tab[a, 3, i] = -1
            if g.kind == "transition":
                tr = hs.transition_for(ph, g.name)
                tab[a, 3, i] = names.index(tr.target)
                tab[a, 4, i] = tr.ends_step
                tab[a, 5, i] = tr.footfall
    return tab


@lru_cache(maxsize=64)
def _bind(model, controller=None, disturbances=()) -> _Bound:
    # Memoized by model (an immutable, hashable value) and controller (by identity): the
    # check and the parameter vector cost more than a compiled compass-gait step map.
    from ._compose import load

    spec = spec_for(model)
    closed = type(model).__name__ == "Biped7"
    if closed:
        if controller is None:
            raise ValueError("backend='fast' compiles the 7-link biped closed by a "
                             "TwistingWalkingController: pass controller=..., or use backend='scipy'")
        from ..hybrid.forces import force_windows

        hs = model.hybrid_system(controller=controller, disturbances=disturbances)
        p = _biped7_parameters(model, controller, force_windows(disturbances))
    elif controller is not None or disturbances:
        raise ValueError(f"backend='fast' has no compiled controller or disturbances for "
                         f"{type(model).__name__}; use backend='scipy'")
    else:
        p = kernel_params(model)
        hs = model.hybrid
    names = tuple(hs.phases)
    guards = tuple(tuple(g.name for g in hs.phases[ph].guards) for ph in names)
    if closed:
        # The biped uses the first guards of its kernel's list (6, 9 or 11: without
        # contact checks or friction limit) and one phase per force window, each but
        # the last ending at its window's edge; its tables are built from the system.
        base = spec.guards[0]
        own = [g if k == len(names) - 1 else g[:-1] for k, g in enumerate(guards)]
        ends = [g[-1] == "force_window" for g in guards[:-1]]
        if not (all(ends) and all(g == base[:len(g)] for g in own)):
            raise RuntimeError(f"compiled kernels of Biped7 describe the guards {base} (+ force_window), "
                               f"the model has {guards}")
        spec = replace(spec, phases=names, guards=guards, impulse_dims=(6,) * len(names),
                       impacts_per_step=len(names))
    elif names != spec.phases or guards != spec.guards:
        raise RuntimeError(f"compiled kernels of {type(model).__name__} describe phases {spec.phases} "
                           f"with guards {spec.guards}, the model has {names} with {guards}")
    mod = load(model)
    if mod.HEAD != _HEAD or mod.BAD_START != _BAD_START:
        raise RuntimeError("compiled kernels and hybridgait.fast._api disagree on run_packed's header")
    # The guards' directions, kinds, arming, targets and flags come from the model's own
    # hybrid system; the kernels mirror only its functions (checked by name above).
    ptab, gtab = mod.PTAB, _guard_table(hs, names)
    if closed:
        # Third column (flags of ``_driver.run``): 1, the closed loop's vector field is NaN
        # where the decoupling matrix is singular, a domain error (the reference raises
        # SingularDecouplingError); 2, the sensitivity enters the error norm as on the
        # reference path: inside the law's smoothing layer the variational equations
        # are stiff in directions the state does not excite (the swing foot's angle,
        # exactly 0), and on the state's steps Phi would go unstable.
        ptab = np.array([[hs.phases[ph].dim, len(hs.phases[ph].guards), 3] for ph in names], dtype=np.int64)
        # 12 joint states, then the law's (super-twisting: 6), as the kernel reads them.
        if not np.array_equal(ptab[:, 0], np.full(len(names), mod.PTAB[0, 0] + controller.n_states)):
            raise RuntimeError("compiled kernels of Biped7 disagree with its hybrid system's phases")
    nf = len(model.state_names)
    nk = max(nf, int(np.max(ptab[:, 0])))
    phase0 = hs.phases[hs.initial_phase]
    return _Bound(mod, spec, hs, p, nf, ptab, gtab, controller,
                  ph0=names.index(hs.initial_phase), restrict=phase0.restrict,
                  limit=float(model.max_step_time), validate=state_check(model),
                  step_length=model.step_length, nk=nk,
                  out_size=_HEAD + nk + (spec.impacts_per_step + 1) * (6 + 2 * nk + 8),
                  # The compiled check sees the initial phase's layout: only where it is the full one.
                  check=int(bool(mod.HAS_START_CHECK) and phase0.restrict is None))


def kernel_params(model, ground=0.0) -> np.ndarray:
    """The kernel parameter vector of a passive walker: ``model.p`` (the generated
    modules' order), then the landing level ``ground`` of
    :meth:`~hybridgait.models.base.Walker.hybrid_on_ground` (along the slope normal,
    model length units; 0: the slope line, where the kernels use the factored guards)."""
    return np.append(np.asarray(model.p, dtype=float), float(ground))


def _tolv(tol, t0, limit):
    return np.array([t0, limit, tol.rtol, tol.atol, tol.event, tol.arming])


def _to_kernel(b: _Bound, x_phase):
    """A phase-layout state as the kernels' contiguous ``b.nk``-wide float vector
    (zero-padded: a narrower phase, or the law states the kernels append)."""
    if len(x_phase) == b.nk:
        return np.ascontiguousarray(x_phase, dtype=float)
    x = np.zeros(b.nk)
    x[:len(x_phase)] = x_phase
    return x


def run_raw(b: _Bound, x_phase, ph0, steps, tolv, *, want=False, n_rec=0, n_imp=None):
    """One compiled run; returns the result tuple and the buffers (in the kernels'
    layout, ``b.nk`` wide)."""
    nk = b.nk
    if n_imp is None:
        n_imp = steps * b.spec.impacts_per_step + 1
    bufs = (np.empty(steps), np.empty((steps, nk)), np.empty(n_imp), np.empty((n_imp, 5), np.int64),
            np.empty((n_imp, nk)), np.empty((n_imp, nk)), np.zeros((n_imp, 8)),
            np.empty(n_rec), np.empty((n_rec, nk)), np.empty(n_rec, np.int64), np.empty(nk),
            np.zeros((nk, nk)))
    out = b.mod.run(b.ptab, b.gtab, _to_kernel(b, x_phase), b.p, ph0, steps, want, tolv, *bufs)
    return out, bufs


def simulate_fast(model, x0, *, steps=1, tol=None, method="DOP853", t0=0.0, phase=None,
                  controller=None, disturbances=(), record=True, max_step=np.inf,
                  max_step_time=None, validate=True) -> Trajectory:
    """:func:`hybridgait.simulate` on the compiled backend (same arguments and result)."""
    _check_options(method, max_step, controller, disturbances)
    # Arguments are checked (on the reference's hybrid system, the same phases as the
    # binding's) before any compilation.
    tol, x0, phase_names, name, limit = prepare_run(model, _system(model, controller, disturbances),
                                                    x0, steps, tol, phase, max_step_time, validate,
                                                    t0)
    b = bind(model, controller, disturbances)
    hs = b.hs
    nf = b.nf
    ph0 = phase_names.index(name)
    x_phase = hs.phases[name].from_full(x0)
    refused = start_refusal(model, hs, float(t0), x0, x_phase, name)
    if refused is not None:
        return refused
    tolv = _tolv(tol, float(t0), limit)
    if not record:
        return _simulate_packed(model, b, x0, x_phase, ph0, steps, tolv, limit, float(t0))
    # Recorded runs are not bounded by a buffer: room for every sample, found by rerunning.
    n_rec = 4096
    n_imp = steps * b.spec.impacts_per_step + 1
    while True:
        out, bufs = run_raw(b, x_phase, ph0, steps, tolv, n_rec=n_rec, n_imp=n_imp)
        status, t_end, ph, done, k_imp, k_rec, nfev, gi, code = out
        if k_rec <= n_rec and k_imp <= n_imp:
            break
        # A buffer overflowed (the kernel keeps counting): run again with room for all.
        n_rec, n_imp = max(n_rec, k_rec), max(n_imp, k_imp)
    (_, _, imp_t, imp_i, imp_xm, imp_xp, imp_imp, rec_t, rec_x, rec_ph, _, _) = bufs
    impacts = []
    for k in range(k_imp):
        src, g, tgt, ends, step = (int(v) for v in imp_i[k])
        kind = b.spec.guards[src][g]
        impacts.append(Impact(float(imp_t[k]), kind, phase_names[src],
                              phase_names[tgt], imp_xm[k, :nf].copy(), imp_xp[k, :nf].copy(),
                              imp_imp[k, :_impulse_dim(b, src, kind)].copy(), step, bool(ends),
                              bool(b.gtab[src, 5, g])))
    st = _STATUS[status]
    st, message = _outcome(b, st, steps, limit, done, phase_names[ph], ph, gi, code, t_end,
                           impacts, bufs[10][:nf])
    t_arr, p_arr = rec_t[:k_rec].copy(), rec_ph[:k_rec].copy()
    if b.nk > nf:
        # Samples with the law states: the phase's embedding crops them and keeps the
        # law state of each for the signals, as the reference driver's recording does.
        x_arr = np.array(hs.phases[name].to_full(rec_x[:k_rec]))
    else:
        x_arr = rec_x[:k_rec].copy()
    signals = hs.signals(t_arr, x_arr, p_arr) if hs.signals is not None else {}
    return Trajectory(t_arr, x_arr, p_arr, phase_names, tuple(model.state_names), tuple(impacts),
                      st, message, int(done), int(nfev), signals, model)


def _impulse_dim(b, src, kind):
    """Length of the impulse of a reset: none at a force window's edge."""
    return 0 if kind == "force_window" else b.spec.impulse_dims[src]


def _outcome(b, st, steps, limit, done, pname, ph, gi, code, t_end, impacts, x_end):
    """``(status, message)`` of a run, worded as the reference backend words them.

    The closed loop's exact reasons (with the numbers the reference prints) are
    recomputed in Python from the state at the failure, which costs nothing next to
    the run: a reset's from the model's transition at the impact's pre-impact state,
    and a singular decoupling matrix (NaN vector field in the kernel, which stops at
    that stage) from the controller at the stage's state.
    """
    if b.controller is not None:
        if code and impacts:
            last = impacts[-1]
            tr = b.hs.transition_for(last.source, last.kind)
            reason = tr.reset(last.t, last.state_minus).reason
            return "invalid", f"{reason} at t = {t_end:.6g} ({last.kind}, step {done})"
        if st == "invalid" and gi < 0:
            # The kernel stopped at a stage where its vector field is NaN; x_end is that
            # stage's state, where the reference's controller raises.
            from ..control.walking import linearizing_torques
            from ..hybrid.model import DomainError

            c = b.controller
            try:
                linearizing_torques(c.controller_model, c.outputs, x_end, np.zeros(6))
            except DomainError as exc:
                return "invalid", f"{exc} (near t = {t_end:.6g}, step {done}, phase {pname!r})"
            return "invalid", (f"vector field undefined (NaN) near t = {t_end:.6g} (step {done}, "
                               f"phase {pname!r})")
    return st, _message(b, st, steps, limit, done, pname, ph, gi, code, t_end)


def _message(b, st, steps, limit, done, pname, ph, gi, code, t_end):
    if st == "completed":
        return f"{steps} step(s) completed"
    if st == "failed":
        return _FAILED_MESSAGE
    if st == "no_impact":
        return f"no impact within {limit:g} time units of step {done} (phase {pname!r})"
    if code:
        return f"{b.spec.reasons[code - 1]} at t = {t_end:.6g} ({b.spec.guards[ph][gi]}, step {done})"
    g = b.hs.phases[pname].guards[gi]
    return f"{g.reason or g.name} at t = {t_end:.6g} (step {done}, phase {pname!r})"


def _run_packed(model, b, x0, x_phase, ph0, steps, tolv, limit):
    """``record=False``: one compiled call with one packed output (see ``run_packed``).

    Returns ``(status, message, t_end, phase, steps_done, nfev, impacts, x_end)``.
    """
    nf, nk = b.nf, b.nk
    per = 6 + 2 * nk + 8
    cap = steps * b.spec.impacts_per_step + 1
    out = np.empty(_HEAD + nk + cap * per)
    b.mod.run_packed(b.ptab, b.gtab, _to_kernel(b, x_phase), b.p, ph0, steps, tolv, 0, out)
    status, t_end, ph, done, k_imp, nfev, gi, code = out[:8].tolist()
    status, ph, done, k_imp, nfev, gi, code = (int(v) for v in (status, ph, done, k_imp, nfev, gi, code))
    impacts = _packed_impacts(b, out, min(k_imp, cap))
    st, message = _outcome(b, _STATUS[status], steps, limit, done, b.spec.phases[ph], ph, gi, code,
                           t_end, impacts, out[_HEAD:_HEAD + nf])
    return st, message, t_end, ph, done, nfev, impacts, out[_HEAD:_HEAD + nf].copy()


def _packed_impacts(b, out, count):
    """The first ``count`` impacts of ``run_packed``'s output ``out``, as ``Impact``
    objects holding views of ``out`` (the caller's own buffer: no copies needed),
    cropped from the kernels' layout to the model's."""
    nf, nk = b.nf, b.nk
    per = 6 + 2 * nk + 8
    phase_names, guards = b.spec.phases, b.spec.guards
    impacts = []
    o = _HEAD + nk
    for _ in range(count):
        t, src, g, tgt, ends, step = out[o:o + 6].tolist()
        src = int(src)
        kind = guards[src][int(g)]
        a = o + 6
        impacts.append(_frozen(Impact, t=t, kind=kind, source=phase_names[src],
                               target=phase_names[int(tgt)], state_minus=out[a:a + nf],
                               state_plus=out[a + nk:a + nk + nf],
                               impulse=out[a + 2 * nk:a + 2 * nk + _impulse_dim(b, src, kind)],
                               step=int(step), ends_step=ends != 0,
                               footfall=bool(b.gtab[src, 5, int(g)])))
        o += per
    return tuple(impacts)


def _simulate_packed(model, b, x0, x_phase, ph0, steps, tolv, limit, t0):
    st, message, t_end, ph, done, nfev, impacts, x_end = _run_packed(model, b, x0, x_phase, ph0,
                                                                     steps, tolv, limit)
    last = impacts[-1].state_plus if impacts and st == "completed" else x_end
    return Trajectory(np.array([t0, t_end]), np.array([x0, last]), np.array([ph0, ph]), b.spec.phases,
                      tuple(model.state_names), impacts, st, message, done, nfev, {}, model)


def _tolv_cached(b, tol, t0):
    e = b.tolv.get(id(tol))
    if e is not None and e[0] is tol and e[1] == t0:
        return e[2]
    v = _tolv(tol, t0, b.limit)
    v.flags.writeable = False  # shared by every call (and thread) with this tol
    if len(b.tolv) >= 16:
        b.tolv.clear()
    b.tolv[id(tol)] = (tol, t0, v)  # the entry keeps tol alive: its id is not reused
    return v


def step_map_fast(model, x, *, tol=None, method="DOP853", controller=None, t0=0.0, validate=True,
                  ground=0.0):
    """:func:`hybridgait.step_map` on the compiled backend, without building a Trajectory.

    Everything that depends on the model alone (initial phase, layout, limits, buffer
    sizes) is computed once per model in its binding (:func:`bind`); per call remain
    the state check, one compiled call and the result objects.  ``ground``: the
    footfall lands on the level ``ground`` above the slope line (the system of
    :meth:`~hybridgait.models.base.Walker.hybrid_on_ground`, passive walkers only).
    """
    if method != "DOP853":
        _check_options(method, np.inf, controller, ())
    tol = resolve_tol(tol)
    if ground:  # checked before binding: a refusal must not wait for a compilation
        _check_ground(model, controller, ground)
    b = bind(model, controller)
    p = b.p
    if ground:
        p = b.p.copy()
        p[-1] = ground
    nf = b.nf
    x = np.asarray(x, dtype=float)
    # check_state's checks; it runs (and raises with its message) only when one fails.
    if x.shape != (nf,) or not all(map(math.isfinite, x.tolist())):
        x = check_state(model, x, validate=validate)
    check = b.check if validate else 0
    if validate and b.validate is not None and not check:
        b.validate(x, "x0")
    t0 = t0 if type(t0) is float and math.isfinite(t0) else check_start_time(t0)
    # _to_kernel inlined for the common case (a full-width contiguous state): this is
    # the per-map path, where every call and dtype check counts.
    xin = x if b.restrict is None else np.asarray(b.restrict(x), float)
    if len(xin) != b.nk:
        xin = _to_kernel(b, xin)
    elif not xin.flags.c_contiguous:
        xin = np.ascontiguousarray(xin)
    if b.hs.start_check is not None:
        refused = start_refusal(model, b.hs, float(t0), x, b.hs.phases[b.hs.initial_phase].from_full(x),
                                b.hs.initial_phase)
        if refused is not None:
            return StepResult(False, refused.status, refused.message, np.full(nf, np.nan), np.nan, np.nan,
                              (), 0)
    out = np.empty(b.out_size)
    tolv = _tolv_cached(b, tol, t0)
    b.mod.run_packed(b.ptab, b.gtab, xin, p, b.ph0, 1, tolv, check, out)
    if out[0] == _BAD_START:
        # The compiled validate_state failed: the model's own raises with its message.
        b.validate(x, "x0")
        # It passed (a disagreement at the last bit of a boundary): run unchecked.
        b.mod.run_packed(b.ptab, b.gtab, xin, p, b.ph0, 1, tolv, 0, out)
    status, t_end, ph, done, k_imp, nfev, gi, code, step_length, _ = out[:_HEAD].tolist()
    status, k_imp, nfev = int(status), int(k_imp), int(nfev)
    impacts = _packed_impacts(b, out, min(k_imp, b.spec.impacts_per_step + 1))
    if status != 0:
        ph, done, gi, code = int(ph), int(done), int(gi), int(code)
        st, message = _outcome(b, _STATUS[status], 1, b.limit, done, b.spec.phases[ph], ph, gi, code,
                               t_end, impacts, out[_HEAD:_HEAD + nf])
        return StepResult(False, st, message, np.full(nf, np.nan), np.nan, np.nan, impacts, nfev)
    last = impacts[-1]
    return _frozen(StepResult, success=True, status="completed", message="1 step(s) completed",
                   state=last.state_plus, step_time=last.t - t0,
                   step_length=(step_length if step_length == step_length  # NaN: not compiled
                                else map_length(b, impacts)),
                   impacts=impacts, nfev=nfev)


def _check_ground(model, controller, ground):
    """``ValueError`` for a landing level the kernels cannot take: a model without one
    (the closed-loop biped) or a value that is not a finite number."""
    if controller is not None or not getattr(model, "offset_ground", False):
        raise ValueError(f"{type(model).__name__} cannot land on offset ground (floor heights "
                         "need a passive slope walker)")
    check_finite("ground", ground)


def _frozen(cls, **fields):
    """An instance of the frozen dataclass ``cls`` with every field given, without its
    generated ``__init__`` (one ``object.__setattr__`` per field: about half the Python
    of a compass-gait call).  Only for classes without slots whose ``__post_init__``
    (skipped here) only fills in defaults (``Impact.footfall``: given here); the tests
    compare the results with the ``__init__``-built ones."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def _fd(fun, z, step=np.finfo(float).eps ** (1.0 / 3.0)):
    cols = []
    for j in range(z.size):
        h = step * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        cols.append((np.asarray(fun(zp), float) - np.asarray(fun(zm), float)) / (2 * h))
    return np.column_stack(cols)


def section_jacobian_fast(model, z, *, period=1, tol=None, controller=None):
    """Jacobian of ``P^period`` on the section from the compiled variational equations.

    ``D reduce . D embed . Phi . D restrict . D lift`` with ``Phi`` integrated on
    the map's own steps and the saltation at each impact (see ``_driver``); the
    section maps are linear in every model, and their central differences exact
    to rounding.  Returns None when the map fails.
    """
    return section_map_jacobian_fast(model, z, period=period, tol=tol, controller=controller)[1]


def section_map_jacobian_fast(model, z, *, period=1, tol=None, controller=None):
    """``(P^period(z), J)`` from one compiled run with the variational equations.

    The run with the Jacobian takes the same steps as the run without (the error
    norm sees only the state), so ``P^period(z)`` is the section map of
    ``step_map(..., backend="fast")``.  Returns ``(None, None)`` when the map fails.
    """
    tol = resolve_tol(tol)
    b = bind(model, controller)
    hs = b.hs
    sec = hs.section
    z = np.asarray(z, float)
    x0 = sec.lift(z)
    name = hs.initial_phase
    ph0 = tuple(hs.phases).index(name)
    phase0 = hs.phases[name]
    out, bufs = run_raw(b, phase0.from_full(x0), ph0, period, _tolv(tol, 0.0, model.max_step_time),
                        want=True)
    status, t_end, ph, *_ = out
    if status != 0:
        return None, None
    end_phase = hs.phases[tuple(hs.phases)[ph]]
    n0, n1 = phase0.dim, end_phase.dim
    Phi = bufs[-1][:n1, :n0]
    x_end = end_phase.from_full(bufs[-2][:b.nf])
    D_lift = _fd(lambda v: phase0.from_full(sec.lift(v)), z)
    D_red = _fd(lambda v: sec.reduce(end_phase.to_full(v)), x_end)
    return sec.reduce(end_phase.to_full(x_end)), D_red @ Phi @ D_lift


@dataclass(frozen=True)
class BatchResult:
    """Results of many step maps, one row per start state (nothing else is kept).

    Attributes
    ----------
    states : ndarray, shape (N, keep, n)
        Full post-impact states of the last ``keep`` completed steps (NaN where a
        run completed fewer steps).
    step_times : ndarray, shape (N, keep)
        Duration of each of those steps.
    status : ndarray of str, shape (N,)
        ``"completed"``, ``"fell"``, ``"no_impact"``, ``"invalid"`` or ``"failed"``.
    steps_done : ndarray of int, shape (N,)
    nfev : ndarray of int, shape (N,)
    """

    states: np.ndarray
    step_times: np.ndarray
    status: np.ndarray
    steps_done: np.ndarray
    nfev: np.ndarray

    @property
    def success(self) -> np.ndarray:
        return self.status == "completed"


def _slope_column(model, base, values):
    """Index of the slope ``gamma`` in the kernel parameter vector, if the vector holds
    it verbatim and nothing else in it depends on it (probed at the column's two
    extremes, which ``with_params`` also validates: the slope's valid set is the
    interval ``(-pi/2, pi/2)``, so every value between them is valid too); else None.
    A column of the model's own slope needs no index: its rows are ``base``."""
    found = set()
    for v in {float(values.min()), float(values.max())}:
        p = kernel_params(model.with_params(gamma=v), base[-1])
        diff = np.flatnonzero(p != base)
        if diff.size > 1 or (diff.size == 1 and p[diff[0]] != v):
            return None
        found.update(diff.tolist())
    return found.pop() if len(found) == 1 else (-1 if not found else None)


def _param_rows(model, base, params, N):
    """Kernel parameter rows: ``base`` (the binding's vector) or ``model.with_params``,
    with a ``"ground"`` column (the landing level, :func:`kernel_params`) in the last
    entry."""
    if params is None:
        return np.broadcast_to(base, (N, base.size))
    if "ground" in params:
        params = dict(params)
        ground = np.broadcast_to(np.asarray(params.pop("ground"), float), (N,))
        if not getattr(model, "offset_ground", False):
            raise ValueError(f"params['ground']: {type(model).__name__} cannot land on offset ground")
        if not np.all(np.isfinite(ground)):
            raise ValueError("params['ground'] must be finite (landing levels, model length units)")
        rows = np.array(_param_rows(model, base, params or None, N))
        rows[:, -1] = ground
        return rows
    names = list(params)
    cols = {k: np.broadcast_to(np.asarray(v, float), (N,)) for k, v in params.items()}
    if names == ["gamma"] and N > 8 and np.all(np.isfinite(cols["gamma"])):
        # A column of slopes (a random terrain): one row per value would cost a
        # with_params each, a third of a compiled map.
        j = _slope_column(model, np.asarray(base, float), cols["gamma"])
        if j is not None:
            rows = np.tile(np.asarray(base, float), (N, 1))
            if j >= 0:
                rows[:, j] = cols["gamma"]
            return rows
    rows = np.empty((N, base.size))
    seen = {}  # rows of repeated values (a discrete terrain's few slopes) are built once
    for k in range(N):
        key = tuple(float(cols[c][k]) for c in names)
        row = seen.get(key)
        if row is None:
            row = seen[key] = kernel_params(model.with_params(**dict(zip(names, key))), base[-1])
        rows[k] = row
    return rows


def iter_step_map_batch(model, states, *, params=None, steps=1, keep=1, tol=None, chunk=256,
                        workers=2, executor=None, controller=None):
    """Stream :func:`step_map_batch` in chunks of ``chunk`` rows: yields
    ``(start, BatchResult)`` in order, so that memory stays ``O(chunk)``."""
    require()
    tol = resolve_tol(tol)
    X = np.atleast_2d(np.asarray(states, dtype=float))
    N, n = X.shape
    if n != len(model.state_names):
        raise ValueError(f"states must have shape (N, {len(model.state_names)}), got {X.shape}")
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if not (isinstance(keep, (int, np.integer)) and 1 <= keep <= steps):
        raise ValueError(f"keep must be an integer in [1, steps={steps}], got {keep!r}")
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1):
        raise ValueError(f"chunk must be an integer >= 1, got {chunk!r}")
    b = bind(model, controller)
    if controller is not None and params is not None:
        raise ValueError("params are not supported with a controller (its parameter vector "
                         "includes the controller's); build one model and controller per value")
    hs = b.hs
    ph0 = tuple(hs.phases).index(hs.initial_phase)
    restrict = hs.phases[hs.initial_phase].from_full
    nk = b.nk
    tolv = _tolv(tol, 0.0, model.max_step_time)

    def task(lo):
        hi = min(N, lo + chunk)
        m = hi - lo
        X0 = np.array([_to_kernel(b, restrict(X[lo + k])) for k in range(m)]).reshape(m, nk)
        P = np.ascontiguousarray(_param_rows(model, b.p, None if params is None else
                                             {c: np.broadcast_to(np.asarray(v, float), (N,))[lo:hi]
                                              for c, v in params.items()}, m))
        out_x = np.empty((m, keep, nk))
        out_t = np.empty((m, keep))
        st = np.empty(m, np.int64)
        done = np.empty(m, np.int64)
        nfev = np.empty(m, np.int64)
        # The kernel releases the GIL (nogil), so threads run chunks on all cores.
        b.mod.batch(b.ptab, b.gtab, X0, P, ph0, steps, tolv, keep, out_x, out_t, st, done,
                    nfev)
        return lo, BatchResult(out_x[:, :, :n] if nk > n else out_x, out_t,
                               np.array(_STATUS, dtype=object)[st], done, nfev)

    starts = range(0, N, chunk)
    own = executor is None and workers > 1
    ex = ThreadPoolExecutor(max_workers=workers) if own else executor
    try:
        if ex is None:
            for lo in starts:
                yield task(lo)
        else:
            # At most 2 * workers chunks in flight: results stream, memory stays bounded.
            pending = []
            it = iter(starts)
            for lo in it:
                pending.append(ex.submit(task, lo))
                if len(pending) >= 2 * max(1, workers):
                    yield pending.pop(0).result()
            for f in pending:
                yield f.result()
    finally:
        if own:
            ex.shutdown(wait=True)


def step_map_batch(model, states, *, params=None, steps=1, keep=1, tol=None, chunk=256, workers=2,
                   executor=None, controller=None) -> BatchResult:
    """Apply the step map ``steps`` times to each row of ``states``, compiled.

    Parameters
    ----------
    model : walker model with compiled kernels (see :data:`SUPPORTED`)
    states : array_like, shape (N, n)
        Full-layout start-of-step states.
    params : dict of str -> array_like (N,) or scalar, optional
        Per-row parameter values (``model.with_params(**row)``), e.g. ``{"gamma": slopes}``;
        the key ``"ground"`` sets each row's landing level instead (along the slope
        normal, model length units: :meth:`~hybridgait.models.base.Walker.hybrid_on_ground`).
    steps : int
        Step maps per row (a bifurcation diagram iterates: ``steps=200, keep=100``).
    keep : int
        Number of final post-impact states kept per row.
    tol : Tolerances, optional
    chunk : int
        Rows per task: one compiled call runs ``chunk`` rows, so scheduling costs
        nothing next to the maps.
    workers : int
        Threads (the kernels release the GIL); ignored with ``executor``.
    executor : concurrent.futures.Executor, optional
        Thread pool to run chunks on.
    controller : TwistingWalkingController, optional
        The 7-link biped's closed loop (required for ``Biped7``; not with ``params``).

    Returns
    -------
    BatchResult
    """
    parts = list(iter_step_map_batch(model, states, params=params, steps=steps, keep=keep, tol=tol,
                                     chunk=chunk, workers=workers, executor=executor,
                                     controller=controller))
    if not parts:
        n = len(model.state_names)
        return BatchResult(np.empty((0, keep, n)), np.empty((0, keep)), np.empty(0, object),
                           np.empty(0, np.int64), np.empty(0, np.int64))
    return BatchResult(*(np.concatenate([getattr(r, f) for _, r in parts])
                         for f in ("states", "step_times", "status", "steps_done", "nfev")))


def warm_up(model, controller=None) -> float:
    """Compile (or load from the cache) the kernels of ``model`` (closed by ``controller``,
    the 7-link biped's); returns seconds taken."""
    import time

    t = time.perf_counter()
    b = bind(model, controller)
    x = model.default_guess() if controller is None else controller.start_state()
    ph0 = tuple(b.hs.phases).index(b.hs.initial_phase)
    xp = b.hs.phases[b.hs.initial_phase].from_full(x)
    tolv = _tolv(DEFAULT_TOLERANCES, 0.0, model.max_step_time)
    run_raw(b, xp, ph0, 1, tolv)
    run_raw(b, xp, ph0, 1, tolv, want=True)
    X0 = _to_kernel(b, xp)[None, :]
    b.mod.batch(b.ptab, b.gtab, X0, b.p[None, :].copy(), ph0, 1, tolv, 1,
                np.empty((1, 1, b.nk)), np.empty((1, 1)), np.empty(1, np.int64),
                np.empty(1, np.int64), np.empty(1, np.int64))
    b.mod.run_packed(b.ptab, b.gtab, X0[0], b.p, ph0, 1, tolv, 1, np.empty(b.out_size))
    return time.perf_counter() - t


def _warm_one(item):
    model, closed = item
    controller = None
    if closed:
        # Any controller compiles the same kernels: the default one is built here, so
        # that the user's (which need not pickle) never crosses the process boundary.
        from ..control.walking import TwistingWalkingController

        controller = TwistingWalkingController(model)
    return warm_up(model, controller)


def warm_up_many(items, workers=2) -> list:
    """Compile the kernels of several models in ``workers`` parallel processes.

    ``items``: models, or ``(model, controller)`` pairs (the 7-link biped's closed loop;
    the kernels are those of any controller, so only the model is sent).  Each process compiles its
    share into the disk cache (:func:`cache_dir`), so later processes, and this one,
    load them instead of compiling: on a cold cache it divides the compile time by
    about ``workers``.  Returns the seconds each item took, in order.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    require()
    items = [(item[0], item[1] is not None) if isinstance(item, tuple) else (item, False)
             for item in items]
    if workers <= 1 or len(items) <= 1:
        return [_warm_one(item) for item in items]
    ctx = multiprocessing.get_context("spawn")  # no fork of a process that may hold threads
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        return list(ex.map(_warm_one, items))

