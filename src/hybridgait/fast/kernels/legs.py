"""Guards of the two-legged point-foot walkers, mirroring ``models/_legs.py``.

A fragment of a composed kernel module (see ``hybridgait.fast._compose``).
"""
import math

import numpy as np

from .common import _inline, _jit, plastic_impact  # fragment

# -- two-legged point-foot walkers (models/_legs.py) --------------------------------
_HALF_PI = math.pi / 2


@_inline
def legs_guards(ph, t, x, p, out):
    # _legs.heel_strike_guard, then _legs.fall_guards, in that order.
    out[0] = x[0] + x[1]
    out[1] = x[2]
    out[2] = x[0] + _HALF_PI
    out[3] = x[0] - _HALF_PI


@_inline
def legs_guard(ph, i, t, x, p):
    if i == 0:
        return x[0] + x[1]
    if i == 1:
        return x[2]
    if i == 2:
        return x[0] + _HALF_PI
    return x[0] - _HALF_PI


@_jit
def legs_armed(ph, i, t, x, p):
    # Heel strike only with the swing foot in front (scuff-safe, see _legs).
    return x[1] - x[0] > 0.0


@_inline
def legs_start_ok(x, p):
    # models/_legs.validate_state, operation for operation.
    if not abs(x[0]) < _HALF_PI:
        return False
    height = math.cos(x[0]) - math.cos(x[1])
    ahead = math.sin(x[1]) - math.sin(x[0])
    return not (ahead > 0.1 and height < -1e-9)


@_inline
def legs_heel_reset(flat, x, x_plus, impulse):
    """models/_legs.plastic_heel_strike from the impact matrices ``flat`` (the generated
    ``impact_heel``: floating-base mass matrix and swing-foot Jacobian): the KKT solve,
    relabelling, validity (code 1: the impulse pulls, 2: the trailing foot stays down)."""
    dqm = np.array([x[2], x[3], 0.0, 0.0])
    sol = np.empty(6)
    plastic_impact(flat, 4, 2, dqm, sol)
    x_plus[0] = x[1]
    x_plus[1] = x[0]
    x_plus[2] = sol[1]
    x_plus[3] = sol[0]
    impulse[0] = sol[4]
    impulse[1] = sol[5]
    if sol[5] <= 0:
        return 1
    if sol[3] < 0:
        return 2
    return 0


# Per phase: its dimension and number of guards (the guard table is the model's own,
# ``fast._api._guard_table``).
PTAB_L = np.array([[4, 4]])

