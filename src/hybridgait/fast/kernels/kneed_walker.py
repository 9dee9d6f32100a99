"""Kneed walker kernel description (mirrors ``models/kneed_walker.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``).  The
prefix ``KW_`` is replaced by the stance-leg variant (``lumped_``/``segmented_``)
when composing; the heel strike itself comes from ``kneed_heel_<variant>.py``.

Phase 0 ``unlocked`` (6 states), phase 1 ``locked`` (4 states, the swing knee
straight); the full layout embeds the locked state as ``(th1, th2, th2, dth1,
dth2, dth2)``.  Reset invalidity codes index ``KernelSpec.reasons``.
"""
import math

import numpy as np

from hybridgait.models._generated import kneed_walker as _gen
from .common import _inline, _jit, copy_tuple, plastic_impact  # fragment

_HALF_PI = math.pi / 2
kw_un_rhs_t = _inline(_gen.KW_unlocked_rhs)
kw_lo_rhs_t = _inline(_gen.KW_locked_rhs)
kw_un_jac_t = _inline(_gen.KW_unlocked_rhs_jacobian)
kw_lo_jac_t = _inline(_gen.KW_locked_rhs_jacobian)
kw_un_contact_t = _jit(_gen.KW_unlocked_contact)
kw_lo_contact_t = _jit(_gen.KW_locked_contact)
kw_points_t = _jit(_gen.KW_unlocked_points)
kw_torque_t = _jit(_gen.KW_knee_torque)
kw_impact_knee_t = _jit(_gen.KW_unlocked_impact_knee)
kw_swing_velocity_t = _jit(_gen.KW_unlocked_swing_foot_velocity)


@_inline
def rhs(ph, t, x, p, out):
    if ph == 0:
        copy_tuple(kw_un_rhs_t(t, x, p), out)
    else:
        copy_tuple(kw_lo_rhs_t(t, x, p), out)


@_inline
def jac(ph, t, x, p, out):
    if ph == 0:
        copy_tuple(kw_un_jac_t(t, x, p), out)
    else:
        copy_tuple(kw_lo_jac_t(t, x, p), out)


@_inline
def un_normal_f(x, f, p):
    """Stance-foot normal force (units m1 g) of an unlocked state, given ``f = rhs(x)``."""
    return kw_un_contact_t(x, (f[3], f[4], f[5]), p)[1]


@_inline
def lo_normal_f(z, f, p):
    """Stance-foot normal force (units m1 g) of a locked state, given ``f = rhs(z)``."""
    return kw_lo_contact_t(z, (f[2], f[3]), p)[1]


@_inline
def knee_torque_f(z, f, p):
    return kw_torque_t(z, (f[2], f[3]), p)[0]


@_jit
def normal_force(ph, t, x, p):
    """Stance-foot normal force (units m1 g) in phase ``ph``'s layout."""
    # The accelerations stay a tuple: no allocation per evaluation (Brent calls this).
    if ph == 0:
        return un_normal_f(x, kw_un_rhs_t(t, x, p), p)
    return lo_normal_f(x, kw_lo_rhs_t(t, x, p), p)


@_jit
def knee_torque(t, z, p):
    return knee_torque_f(z, kw_lo_rhs_t(t, z, p), p)


@_inline
def guards_f(ph, t, x, f, p, out):
    # KneedWalker._build_hybrid: (knee, early, un_lift, fall_backward(3), fall_forward)
    # unlocked, (heel, unlock, lo_lift, fall_backward(2), fall_forward) locked.  The
    # force and torque guards take the accelerations of the step's last stage
    # ``f = rhs(t, x)`` (the engine's only call of the guards; no ``guards`` of its own).
    if ph == 0:
        out[0] = x[2] - x[1]
        out[1] = kw_points_t(x, p)[7] - p[8]
        out[2] = un_normal_f(x, f, p)
        out[3] = x[3]
        out[4] = x[0] + _HALF_PI
    else:
        out[0] = locked_heel(x, p)
        out[1] = knee_torque_f(x, f, p)
        out[2] = lo_normal_f(x, f, p)
        out[3] = x[2]
        out[4] = x[0] + _HALF_PI


@_inline
def locked_heel(x, p):
    # KneedWalker._build_hybrid's heel strike: on the slope the factored th1 + th2; on a
    # level p[8] above it (Walker.hybrid_on_ground, fast._api.kernel_params) the straight
    # swing leg's foot height above the level.
    if p[8] == 0.0:
        return x[0] + x[1]
    return kw_points_t(np.array([x[0], x[1], x[1]]), p)[7] - p[8]


@_jit
def guard(ph, i, t, x, p):
    # One guard of ``guards_f``, for Brent: the force and torque guards need the
    # accelerations, and only the guard being located should pay for them.
    if ph == 0:
        if i == 0:
            return x[2] - x[1]
        if i == 1:
            return kw_points_t(x, p)[7] - p[8]
        if i == 2:
            return normal_force(0, t, x, p)
        if i == 3:
            return x[3]
        return x[0] + _HALF_PI
    if i == 0:
        return locked_heel(x, p)
    if i == 1:
        return knee_torque(t, x, p)
    if i == 2:
        return normal_force(1, t, x, p)
    if i == 3:
        return x[2]
    return x[0] + _HALF_PI


@_inline
def start_ok(x, p):
    # KneedWalker.validate_state, operation for operation (l1 = 1 + beta).
    if not abs(x[0]) < _HALF_PI:
        return False
    if x[2] - x[1] > 1e-9:
        return False
    foot = kw_points_t(x, p)
    l1 = 1.0 + p[3]
    return not (foot[6] > 0.1 * l1 and foot[7] < -1e-9 * l1)


@_inline
def step_length_of(x_minus, p):
    # KneedWalker.step_length: the swing foot's x at heel strike (full layout).
    return kw_points_t(x_minus, p)[6]


HAS_START_CHECK = True


@_jit
def armed(ph, i, t, x, p):
    if ph == 0:
        # Early heel strike only counts with the swing foot in front of the stance foot.
        return kw_points_t(x, p)[6] > 0.0
    # Heel strike only with the foot in front (th2 > th1): scuff-safe.
    return x[1] - x[0] > 0.0


@_inline
def embed(ph, x, out):
    if ph == 0:
        for j in range(6):
            out[j] = x[j]
    else:
        out[0] = x[0]
        out[1] = x[1]
        out[2] = x[1]
        out[3] = x[2]
        out[4] = x[3]
        out[5] = x[3]


@_jit
def knee_strike(x, p, z, impulse):
    """KneedWalker.knee_strike (codes 1-5)."""
    flat = np.empty(40)
    copy_tuple(kw_impact_knee_t(x, p), flat)
    dqm = np.array([x[3], x[4], x[5], 0.0, 0.0])
    sol = np.empty(8)
    plastic_impact(flat, 5, 3, dqm, sol)
    z[0] = x[0]
    z[1] = x[1]
    z[2] = sol[0]
    z[3] = sol[1]
    impulse[0] = sol[5]
    impulse[1] = sol[6]
    impulse[2] = sol[7]
    if sol[6] < 0:
        return 1
    q = np.array([z[0], z[1], z[1]])
    pts = kw_points_t(q, p)
    # Below the ground: the level p[8] in front of the stance foot, the slope behind.
    if pts[7] < (p[8] if pts[6] > 0 else 0.0):
        return 2 if pts[6] > 0 else 3
    if knee_torque(0.0, z, p) > 0:
        return 4
    if normal_force(1, 0.0, z, p) <= 0:
        return 5
    return 0


@_jit
def reset(ph, i, t, x, p, x_plus, impulse):
    if ph == 0:
        return knee_strike(x, p, x_plus, impulse)
    d_st, d_sw, v_trail = heel_rates(x, p, impulse)
    x_plus[0] = x[1]
    x_plus[1] = x[0]
    x_plus[2] = x[0]
    x_plus[3] = d_sw
    x_plus[4] = d_st
    x_plus[5] = d_st
    if impulse[1] <= 0:
        return 6
    if v_trail < 0:
        return 7
    if normal_force(0, 0.0, x_plus, p) <= 0:
        return 8
    f = np.empty(6)
    copy_tuple(kw_un_rhs_t(0.0, x_plus, p), f)
    if f[5] - f[4] >= 0:
        return 9
    return 0


PTAB = np.array([[6, 5], [4, 5]])
