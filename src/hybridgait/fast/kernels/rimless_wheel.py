"""Rimless wheel kernel description (mirrors ``models/rimless_wheel.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``): it
defines the names the engine calls, ``rhs``, ``jac``, ``guards``, ``armed``,
``reset``, ``embed`` and the phase table ``PTAB``.
"""
import math  # noqa: F401

import numpy as np

from hybridgait.models._generated import rimless_wheel as _gen
from .common import _inline, _jit, copy_tuple, identity_embed, plastic_impact  # fragment  # noqa: F401

# -- rimless wheel --------------------------------------------------------------------
rw_rhs_t = _inline(_gen.rhs)
rw_jac_t = _inline(_gen.rhs_jacobian)
rw_impact_t = _jit(_gen.impact_spoke)


@_inline
def rw_rhs(ph, t, x, p, out):
    copy_tuple(rw_rhs_t(t, x, p), out)


@_inline
def rw_jac(ph, t, x, p, out):
    copy_tuple(rw_jac_t(t, x, p), out)


@_inline
def rw_strike(x, p):
    # RimlessWheel._build_hybrid's spoke strike: on the slope at th = -alpha (p[5]); on a
    # level p[6] above it (Walker.hybrid_on_ground, fast._api.kernel_params) the front
    # foot's height above the level, 2 l sin(alpha) sin(th + alpha) - p[6] (l = p[2]).
    if p[6] == 0.0:
        return x[0] + p[5]
    return 2.0 * p[2] * math.sin(p[5]) * math.sin(x[0] + p[5]) - p[6]


@_inline
def rw_guards(ph, t, x, p, out):
    # The spoke strike, rolling back, and the rear spoke at th = +alpha.
    out[0] = rw_strike(x, p)
    out[1] = x[1]
    out[2] = x[0] - p[5]


@_inline
def rw_guard(ph, i, t, x, p):
    if i == 0:
        return rw_strike(x, p)
    return x[1] if i == 1 else x[0] - p[5]


@_jit
def rw_armed(ph, i, t, x, p):
    # The spoke strike with the front foot ahead of the stance foot (its x is
    # 2 l sin(alpha) cos(th + alpha)); the rear spoke while rolling backward.
    if i == 0:
        return math.cos(x[0] + p[5]) > 0.0
    return x[1] > 0.0 if i == 2 else True


@_jit
def rw_reset(ph, i, t, x, p, x_plus, impulse):
    """RimlessWheel.spoke_strike: plastic impact; the new stance spoke is at th + 2 alpha."""
    flat = np.empty(15)
    copy_tuple(rw_impact_t(x, p), flat)
    dqm = np.array([x[1], 0.0, 0.0])
    sol = np.empty(5)
    plastic_impact(flat, 3, 2, dqm, sol)
    x_plus[0] = x[0] + 2.0 * p[5]
    x_plus[1] = sol[0]
    impulse[0] = sol[3]
    impulse[1] = sol[4]
    return 0 if sol[4] > 0 else 1


PTAB_R = np.array([[2, 3]])


rhs, jac, guards, armed, reset, embed = rw_rhs, rw_jac, rw_guards, rw_armed, rw_reset, identity_embed
guard = rw_guard
PTAB = PTAB_R
