"""The compiled hybrid driver: phases, guards with arming, resets, saltation.

:func:`run` is the loop of :func:`hybridgait.hybrid.simulate` (with the event layer
of :func:`hybridgait.hybrid.integrate.integrate_phase`) compiled in one piece:

* guards are found by a sign change between accepted steps (in the guard's
  direction) and located by Brent's method on the 7th-order dense output;
* a guard with an ``armed`` rule is kept only if the rule holds at the located
  crossing; any other guard only once it has been at least ``arming`` on its
  pre-crossing side since the phase began (so the exact zero just after an
  impact never fires);
* the earliest crossing of the step wins; a transition guard applies the reset
  and continues in the target phase, a fall or invalid guard ends the run.

A model enters as compiled functions (see :mod:`.kernels`), all taking the
phase index ``ph``: ``rhs(ph, t, x, p, out)``, ``jac(ph, t, x, p, out)`` (flat
``n x n`` row-major ``df/dx``), ``guards_f(ph, t, x, f, p, out)`` (all guard values,
given ``f = rhs(t, x)``: called after every accepted step with DOP853's last stage;
``kernels/common.py``'s default ignores ``f`` and calls the model's ``guards(ph, t,
x, p, out)``) and ``guard(ph, i, t, x, p)`` (one, for Brent), ``armed(ph, i, t,
x, p)``, ``reset(ph, i, t, x, p, x_plus, impulse) -> code`` (0: valid) and
``embed(ph, x, out)`` (phase layout to the full layout), plus integer tables of
the guards (direction, kind, arming rule, target phase, ends-step, footfall).

With ``want`` the sensitivity ``Phi = dx(t)/dx0`` is integrated alongside the
state on the *same* steps: the error norm sees the state only, so the map and the
reference backend take identical steps, and ``Phi`` is the derivative of the
computed map at that mesh (internal numerical differentiation).  At an
intermediate impact ``Phi`` jumps by the saltation matrix
``S = DR + (f+ - DR f-) g_x / (g_x f- + g_t)``; at the impact that ends the map
only the event-time correction applies, ``DR (I - f- g_x / (g_x f- + g_t))``,
as in :mod:`hybridgait.analysis.jacobian`.  ``DR``, ``g_x`` and ``g_t`` are
central differences with the step ``eps**(1/3) max(1, |x_j|)``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._dop853 import dense_coefficients, dense_eval, deriv, initial_step, step  # fragment

COMPLETED, FELL, NO_IMPACT, INVALID, FAILED = 0, 1, 2, 3, 4
#: Status names, indexed by the codes above (those of :data:`hybridgait.hybrid.STATUSES`).
STATUS_NAMES = ("completed", "fell", "no_impact", "invalid", "failed")
KIND_TRANSITION, KIND_FALL, KIND_INVALID = 0, 1, 2
_EPS = np.finfo(np.float64).eps
_FD = _EPS ** (1.0 / 3.0)
_MAX_GUARDS = 16


@njit(cache=True, inline="always")
def crossed(g_old, g_new, direction):
    if direction > 0:
        return g_old < 0.0 <= g_new
    if direction < 0:
        return g_old > 0.0 >= g_new
    return (g_old < 0.0 <= g_new) or (g_old > 0.0 >= g_new)


@njit(cache=True, inline="always")
def _guard_on_dense(ph, i, t, t_old, h, y_old, F, n, p, xt, gv):
    dense_eval(t, t_old, h, y_old, F, n, xt)
    return guard(ph, i, t, xt, p)


@njit(cache=True, _nrt=False)  # allocates nothing: see _dop853
def brent(ph, i, xa, xb, xtol, rtol, t_old, h, y_old, F, n, p, xt, gv):
    """scipy's ``brentq`` (``Zeros/brentq.c``, maxiter 100) on guard ``i`` of the dense output."""
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre = _guard_on_dense(ph, i, xpre, t_old, h, y_old, F, n, p, xt, gv)
    fcur = _guard_on_dense(ph, i, xcur, t_old, h, y_old, F, n, p, xt, gv)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (math.copysign(1.0, fpre) != math.copysign(1.0, fcur)):
            xblk = xpre
            fblk = fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _guard_on_dense(ph, i, xcur, t_old, h, y_old, F, n, p, xt, gv)
    return xcur


@njit(cache=True)
def _saltation(ph, i, target, last, te, xe, n, nt, nc, p, phi_out,
               dims_full, scratch, gv, xp, imp):
    """Update the sensitivity across the impact of guard ``i`` (see the module docstring).

    ``xe`` holds the pre-impact ``(x, vec Phi)``; the new ``Phi`` (``nt x nc``) is
    written to ``phi_out``.
    """
    xw = scratch[0]
    fm = scratch[1]
    gx = scratch[2]
    fp = scratch[3]
    DR = np.empty((nt, n))
    rp = np.empty(dims_full)
    rm = np.empty(dims_full)
    for j in range(n):
        xw[j] = xe[j]
    for j in range(n):
        hj = _FD * max(1.0, abs(xe[j]))
        xw[j] = xe[j] + hj
        gp = guard(ph, i, te, xw, p)
        reset(ph, i, te, xw, p, rp, imp)
        xw[j] = xe[j] - hj
        gm = guard(ph, i, te, xw, p)
        reset(ph, i, te, xw, p, rm, imp)
        xw[j] = xe[j]
        gx[j] = (gp - gm) / (2.0 * hj)
        for r in range(nt):
            DR[r, j] = (rp[r] - rm[r]) / (2.0 * hj)
    ht = _FD * max(1.0, abs(te))
    gt = (guard(ph, i, te + ht, xw, p) - guard(ph, i, te - ht, xw, p)) / (2.0 * ht)
    rhs(ph, te, xw, p, fm)
    den = gt
    for j in range(n):
        den += gx[j] * fm[j]
    # M = DR - c g_x / den with c = DR f- (last impact) or DR f- - f+ (otherwise).
    c = np.empty(nt)
    for r in range(nt):
        acc = 0.0
        for j in range(n):
            acc += DR[r, j] * fm[j]
        c[r] = acc
    if not last:
        rhs(target, te, xp, p, fp)
        for r in range(nt):
            c[r] -= fp[r]
    for r in range(nt):
        for col in range(nc):
            acc = 0.0
            gphi = 0.0
            for j in range(n):
                v = xe[n + j * nc + col]
                acc += DR[r, j] * v
                gphi += gx[j] * v
            phi_out[r * nc + col] = acc - c[r] * gphi / den


@njit(cache=True, nogil=True)
def run(ptab, gtab, x0, p, ph0, n_steps, want, tolv,
        step_t, step_x, imp_t, imp_i, imp_xm, imp_xp, imp_imp, rec_t, rec_x, rec_ph,
        x_end, jac_out):
    """Simulate up to ``n_steps`` step-ending impacts from ``x0`` (phase ``ph0`` layout).

    ``ptab (n_phases, 2)``: dimension and number of guards of each phase;
    ``gtab (n_phases, 6, max_guards)``: per guard its direction, kind (0
    transition, 1 fall, 2 invalid), whether it has an ``armed`` rule, target phase,
    whether it ends a step and whether it is a footfall.  ``tolv = (t0, t_limit, rtol, atol, event,
    arming)``.  (Arguments are packed so that every call stays under CPython's
    30-argument limit beyond which it passes them as a tuple, which numba can only
    type by turning the functions into uncacheable first-class function pointers.)

    Buffers (filled, never resized): ``step_t (n_steps,)`` and ``step_x (n_steps,
    nf)`` the time and full post-impact state of each completed step; ``imp_*``
    the first ``len(imp_t)`` impacts (``imp_i`` rows: source phase, guard, target
    phase, ends-step, step index); ``rec_*`` the first ``len(rec_t)`` accepted
    samples (length 0: no recording); ``x_end`` the final full-layout state;
    ``jac_out (nf, nf)``: with ``want``, its top-left block is the sensitivity of
    the final phase-layout state to ``x0``.

    Returns ``(status, t_end, phase, steps_done, n_impacts, n_samples, nfev,
    guard, reason)``; ``guard`` is the guard that ended the run (-1 if none),
    ``reason`` the reset's invalidity code.  ``n_samples > len(rec_t)`` means the
    recording overflowed.
    """
    t0, t_limit, rtol, atol, ev_tol, arming = tolv[0], tolv[1], tolv[2], tolv[3], tolv[4], tolv[5]
    dims = ptab[:, 0]
    ngs = ptab[:, 1]
    nan_cols = ptab.shape[1] > 2
    gdir = gtab[:, 0, :]
    gkind = gtab[:, 1, :]
    garm = gtab[:, 2, :]
    gtarget = gtab[:, 3, :]
    gends = gtab[:, 4, :]
    nf = step_x.shape[1]
    mmax = nf + nf * nf
    y = np.zeros(mmax)
    y_new = np.zeros(mmax)
    f = np.zeros(mmax)
    tmp = np.zeros(mmax)
    scale = np.zeros(mmax)
    y1 = np.zeros(mmax)
    f1 = np.zeros(mmax)
    xt = np.zeros(mmax)
    K = np.zeros((16, mmax))
    F = np.zeros((7, mmax))
    Ab = np.zeros(nf * nf)
    gv = np.zeros(_MAX_GUARDS)
    g_old = np.zeros(_MAX_GUARDS)
    g_new = np.zeros(_MAX_GUARDS)
    pre = np.zeros(_MAX_GUARDS, dtype=np.bool_)
    xfull = np.zeros(nf)
    xplus = np.zeros(nf)
    imp = np.zeros(imp_imp.shape[1])
    scratch = np.zeros((4, nf))
    phi_new = np.zeros(nf * nf)
    mi = imp_t.shape[0]
    mr = rec_t.shape[0]

    ph = ph0
    n = dims[ph]
    nc = n
    for j in range(n):
        y[j] = x0[j]
    if want:
        for r in range(n):
            for c in range(nc):
                y[n + r * nc + c] = 1.0 if r == c else 0.0
    t = t0
    step_start = t0
    done = 0
    nfev = 0
    n_imp = 0
    n_rec = 0
    if mr > 0:
        embed(ph, y, xfull)
        rec_t[0] = t
        rec_ph[0] = ph
        for j in range(nf):
            rec_x[0, j] = xfull[j]
        n_rec = 1
    while True:
        n = dims[ph]
        # PTAB's optional third column, bit 0: a NaN vector field is a domain error (see
        # ``step``); bit 1: the sensitivity enters the error norm, as on the reference
        # path (a stiff closed loop whose state does not excite its stiff directions
        # would otherwise let Phi go unstable on the state's steps).
        flags = ptab[ph, 2] if nan_cols else 0
        nan_stop = flags & 1 != 0
        m = n + n * nc if want else n
        n_err = m if flags & 2 != 0 else n
        ng = ngs[ph]
        t_max = step_start + t_limit
        deriv(ph, p, n, nc, want, Ab, t, y, f)
        h_abs = initial_step(ph, p, n, nc, want, Ab, t, y, f, t_max, m, n_err, rtol, atol,
                             y1, f1, scale)
        nfev += 2
        guards_f(ph, t, y, f, p, g_old)
        for i in range(ng):
            if gdir[ph, i] != 0:
                pre[i] = gdir[ph, i] * g_old[i] < -arming
            else:
                pre[i] = abs(g_old[i]) > arming
        while True:
            ok, t_new, h, h_next, ne = step(ph, p, n, nc, want, Ab, t, y, f, h_abs, t_max,
                                            m, n_err, rtol, atol, K, y_new, tmp, scale, nan_stop)
            nfev += ne
            if not ok:
                if h != h:
                    # NaN vector field (outside its domain): invalid, as the reference's
                    # DomainError; x_end is the offending stage's state, for the reason.
                    embed(ph, tmp, x_end)
                    return INVALID, t, ph, done, n_imp, n_rec, nfev, -1, 0
                embed(ph, y, x_end)
                return FAILED, t, ph, done, n_imp, n_rec, nfev, -1, 0
            # f = f(t_new, y_new), DOP853's last stage (first-same-as-last): the next
            # step's first stage, and the guards' accelerations.
            for j in range(m):
                f[j] = K[12, j]
            guards_f(ph, t_new, y_new, f, p, g_new)
            best_t = np.inf
            best_i = -1
            have_dense = False
            for i in range(ng):
                if not crossed(g_old[i], g_new[i], gdir[ph, i]):
                    continue
                if not garm[ph, i] and not pre[i]:
                    continue
                if not have_dense:
                    nfev += dense_coefficients(ph, p, n, nc, want, Ab, t, y, y_new, h, m,
                                               K, F, tmp)
                    have_dense = True
                te = brent(ph, i, t, t_new, ev_tol, 4.0 * _EPS, t, h, y, F, n, p, xt, gv)
                dense_eval(te, t, h, y, F, n, xt)
                if garm[ph, i] and not armed(ph, i, te, xt, p):
                    continue
                if te < best_t:
                    best_t = te
                    best_i = i
            for i in range(ng):
                if gdir[ph, i] != 0:
                    pre[i] = pre[i] or gdir[ph, i] * g_new[i] < -arming
                else:
                    pre[i] = pre[i] or abs(g_new[i]) > arming
            if best_i >= 0:
                break
            if mr > 0:
                if n_rec < mr:
                    embed(ph, y_new, xfull)
                    rec_t[n_rec] = t_new
                    rec_ph[n_rec] = ph
                    for j in range(nf):
                        rec_x[n_rec, j] = xfull[j]
                n_rec += 1
            if t_new >= t_max:
                embed(ph, y_new, x_end)
                return NO_IMPACT, t_new, ph, done, n_imp, n_rec, nfev, -1, 0
            t = t_new
            for j in range(m):
                y[j] = y_new[j]
            for i in range(ng):
                g_old[i] = g_new[i]
            h_abs = h_next
        # -- the earliest armed crossing of this step: an impact or the end ---------
        te = best_t
        i = best_i
        dense_eval(te, t, h, y, F, m, xt)
        embed(ph, xt, xfull)
        if mr > 0:
            if n_rec < mr:
                rec_t[n_rec] = te
                rec_ph[n_rec] = ph
                for j in range(nf):
                    rec_x[n_rec, j] = xfull[j]
            n_rec += 1
        if gkind[ph, i] != KIND_TRANSITION:
            for j in range(nf):
                x_end[j] = xfull[j]
            return (FELL if gkind[ph, i] == KIND_FALL else INVALID), te, ph, done, n_imp, n_rec, \
                nfev, i, 0
        target = gtarget[ph, i]
        ends = gends[ph, i]
        code = reset(ph, i, te, xt, p, xplus, imp)
        nt = dims[target]
        if n_imp < mi:
            imp_t[n_imp] = te
            imp_i[n_imp, 0] = ph
            imp_i[n_imp, 1] = i
            imp_i[n_imp, 2] = target
            imp_i[n_imp, 3] = ends
            imp_i[n_imp, 4] = done
            for j in range(nf):
                imp_xm[n_imp, j] = xfull[j]
            for j in range(imp.shape[0]):
                imp_imp[n_imp, j] = imp[j]
        embed(target, xplus, xfull)
        if n_imp < mi:
            for j in range(nf):
                imp_xp[n_imp, j] = xfull[j]
        n_imp += 1
        if mr > 0:
            if n_rec < mr:
                rec_t[n_rec] = te
                rec_ph[n_rec] = target
                for j in range(nf):
                    rec_x[n_rec, j] = xfull[j]
            n_rec += 1
        if code != 0:
            embed(ph, xt, x_end)
            return INVALID, te, ph, done, n_imp, n_rec, nfev, i, code
        last = ends != 0 and done + 1 == n_steps
        if want:
            _saltation(ph, i, target, last, te, xt, n, nt, nc, p, phi_new,
                       nf, scratch, gv, xplus, imp)
            for j in range(nt * nc):
                y[nt + j] = phi_new[j]
        for j in range(nt):
            y[j] = xplus[j]
        t = te
        ph = target
        if ends:
            step_t[done] = te
            for j in range(nf):
                step_x[done, j] = xfull[j]
            done += 1
            step_start = te
            if done == n_steps:
                for j in range(nf):
                    x_end[j] = xfull[j]
                if want:
                    for r in range(nt):
                        for c in range(nc):
                            jac_out[r, c] = y[nt + r * nc + c]
                return COMPLETED, te, ph, done, n_imp, n_rec, nfev, i, 0


@njit(cache=True, nogil=True)
def batch(ptab, gtab, X0, P, ph0, n_steps, tolv, keep,
          out_x, out_t, out_status, out_done, out_nfev):
    """``len(X0)`` independent runs of ``n_steps`` steps; row ``k`` uses ``P[k]``.

    Keeps, per run, the post-impact states and times of the last ``keep`` completed
    steps (``out_x (N, keep, nf)``, ``out_t (N, keep)``; NaN where fewer steps
    completed), the status code and the number of completed steps.  Nothing else
    is stored: memory is ``O(N keep nf)`` whatever ``n_steps``.
    """
    nf = X0.shape[1]
    step_t = np.empty(n_steps)
    step_x = np.empty((n_steps, nf))
    imp_t = np.empty(0)
    imp_i = np.empty((0, 5), dtype=np.int64)
    imp_x = np.empty((0, nf))
    imp_imp = np.empty((0, 8))
    rec_t = np.empty(0)
    rec_x = np.empty((0, nf))
    rec_ph = np.empty(0, dtype=np.int64)
    x_end = np.empty(nf)
    jac_out = np.empty((nf, nf))
    for k in range(X0.shape[0]):
        status, t_end, ph, done, n_imp, n_rec, nfev, g, code = run(
            ptab, gtab, X0[k], P[k], ph0, n_steps, False,
            tolv, step_t, step_x, imp_t, imp_i, imp_x, imp_x, imp_imp, rec_t, rec_x, rec_ph,
            x_end, jac_out)
        out_status[k] = status
        out_done[k] = done
        out_nfev[k] = nfev
        for s in range(keep):
            src = done - keep + s
            if src >= 0:
                out_t[k, s] = step_t[src] - (step_t[src - 1] if src > 0 else tolv[0])
                for j in range(nf):
                    out_x[k, s, j] = step_x[src, j]
            else:
                out_t[k, s] = np.nan
                for j in range(nf):
                    out_x[k, s, j] = np.nan


#: Length of :func:`run_packed`'s header.
HEAD = 10
#: ``status`` in :func:`run_packed`'s header when ``check`` found the start state invalid.
BAD_START = -1


@njit(cache=True, nogil=True)
def run_packed(ptab, gtab, x0, p, ph0, n_steps, tolv, check, out):
    """:func:`run` without recording, its results packed into one flat array.

    Every array argument of a compiled call costs a type check on the way in, and
    every returned object a conversion on the way out; for a single step map those
    cost as much as the map itself.  ``out`` receives a header of :data:`HEAD`
    entries, ``status, t_end, phase, steps_done, n_impacts, nfev, guard, code,
    step_length, 0``, the final full state (``nf``), then per impact (as many as fit)
    ``t, source, guard, target, ends_step, step, x_minus (nf), x_plus (nf), impulse (8)``.

    With ``check`` nonzero the start state is first checked by the model's
    ``start_ok`` (its ``validate_state``, compiled); if it fails, ``status`` is
    :data:`BAD_START` and nothing runs.  ``step_length`` is the sum of the model's
    ``step_length_of`` at the pre-impact states of the footfalls (``gtab`` row 5) of
    the last step that ended: one footfall for most models, two for a stride (NaN
    without an ended step, or for a model that does not compile it).
    """
    nf = x0.shape[0]
    for j in range(HEAD):
        out[j] = 0.0
    if check != 0 and not start_ok(x0, p):  # noqa: F821 (the model fragment's)
        out[0] = BAD_START
        return
    per = 6 + 2 * nf + 8
    cap = (out.shape[0] - HEAD - nf) // per
    step_t = np.empty(n_steps)
    step_x = np.empty((n_steps, nf))
    imp_t = np.empty(cap)
    imp_i = np.empty((cap, 5), dtype=np.int64)
    imp_xm = np.empty((cap, nf))
    imp_xp = np.empty((cap, nf))
    imp_imp = np.zeros((cap, 8))
    rec_t = np.empty(0)
    rec_x = np.empty((0, nf))
    rec_ph = np.empty(0, dtype=np.int64)
    x_end = np.empty(nf)
    jac_out = np.empty((nf, nf))
    status, t_end, ph, done, n_imp, n_rec, nfev, g, code = run(
        ptab, gtab, x0, p, ph0, n_steps, False, tolv, step_t, step_x, imp_t, imp_i, imp_xm,
        imp_xp, imp_imp, rec_t, rec_x, rec_ph, x_end, jac_out)
    out[0] = status
    out[1] = t_end
    out[2] = ph
    out[3] = done
    out[4] = n_imp
    out[5] = nfev
    out[6] = g
    out[7] = code
    out[8] = np.nan
    for j in range(nf):
        out[HEAD + j] = x_end[j]
    length = 0.0  # the footfalls' step lengths since the last step-ending impact
    for k in range(min(n_imp, cap)):
        o = HEAD + nf + k * per
        out[o] = imp_t[k]
        for c in range(5):
            out[o + 1 + c] = imp_i[k, c]
        if gtab[imp_i[k, 0], 5, imp_i[k, 1]] != 0:
            length += step_length_of(imp_xm[k], p)  # noqa: F821 (the model fragment's)
        if imp_i[k, 3] != 0:
            out[8] = length
            length = 0.0
        for j in range(nf):
            out[o + 6 + j] = imp_xm[k, j]
            out[o + 6 + nf + j] = imp_xp[k, j]
        for j in range(8):
            out[o + 6 + 2 * nf + j] = imp_imp[k, j]
