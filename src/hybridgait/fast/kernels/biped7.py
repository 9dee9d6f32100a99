"""7-link biped closed loop kernel description (mirrors ``models/biped7.py`` with
``control/walking.py``, ``control/outputs.py`` and ``control/laws.py``).

A fragment of a composed kernel module (see ``hybridgait.fast._compose``).  One
phase, ``single_support``, closed by the walking controller: the outputs of eq.
(16), the input-output linearization of eq. (17-18) computed on a controller model
(which may differ from the plant), and an auxiliary law.  The phase state is the
12 joint angles and rates, followed for the super-twisting law by its 6 integral
states ``w`` (18 states; the binding's phase table says which, and every step starts
with ``w = 0``, as ``Biped7.hybrid_system``).  Everything the Python side knows of the
model and the controller arrives in the parameter vector ``p``
(``fast._api._biped7_parameters`` writes it):

==========  ===============================================================
``p[0:16]``   plant parameters (``models._generated.biped7.PARAMETERS``)
``p[16:32]``  controller-model parameters (same order)
``p[32:36]``  outputs: step length ``s``, hip ratio ``mu``, foot height ``d``,
              target offset ``delta``
``p[36:39]``  law: code (0 finite-time eq. 20, 1 twisting, 2 PD, 3 super-twisting),
              exponent ``alpha``, smoothing ``eps``
``p[39:45]``  first gains (``k1``, ``r1``, ``kp`` or the super-twisting ``k1``), one
              per output
``p[45:51]``  second gains (``k2``, ``r2``, ``kd`` or the super-twisting ``k2``)
``p[51:57]``  third gains (the super-twisting ``c``; unused by the others)
``p[57:60]``  impact (0 pinned, 1 floating), friction coefficient (``inf``:
              no cone), check contact (0 or 1)
``p[60]``     1 when the controller model is the plant and the law is stateless:
              the right-hand side then returns the commanded accelerations, as the
              reference's does (``docs/biped7.md``), and computes torques only for
              the guards
``p[61]``     number of phases: the force windows of the disturbances
``p[62+8k:]`` phase ``k``: end of its window ``t_hi`` (``inf`` for the last),
              number of active forces (0 to 2), then per force the point's index
              (``POINTS``), ``fx``, ``fy`` (N)
==========  ===============================================================

Guards in the model's order (``Biped7.hybrid_system``): heel strike, scuff, swing
heel, swing toe, fall, decoupling, then the contact margins lift-off, CoP toe, CoP
heel, slip back, slip forward (as many as the model has: 6, 9 or 11), then, in every
phase but the last, the end of its force window.  Where
the decoupling matrix is singular the vector field is NaN (the reference raises
there): the binding marks the phase so that the run stops at that stage, invalid,
and the Python side reports the reference's reason.
"""
import math

import numpy as np

from hybridgait.models._generated import biped7 as _gen
from .common import _inline, _jit, copy_tuple, plastic_impact  # fragment  # noqa: F401

b7_points_t = _jit(_gen.points)
b7_jacobians_t = _jit(_gen.point_jacobians)
b7_mass_t = _jit(_gen.mass_matrix)
b7_forward_t = _jit(_gen.forward_dynamics)
b7_momentum_t = _jit(_gen.momentum)
b7_floating_t = _jit(_gen.impact_floating)
# The controller's kinematics and inverse dynamics: the generated functions the
# reference's closed loop calls (``WalkingOutputs.evaluate_floats``,
# ``ScalarClosedLoop.torques``), so both backends do the same float operations.
b7_walking_t = _jit(_gen.walking_kinematics)
b7_walking_jacobian_t = _jit(_gen.walking_jacobian)
b7_inverse_t = _jit(_gen.inverse_dynamics)

_FD_STEP = np.finfo(np.float64).eps ** (1.0 / 3.0)
#: controls.outputs.SINGULAR_DETERMINANT, models.biped7.FOOT_PENETRATION
_SINGULAR = 1e-8
_PENETRATION = 1e-3
_ANKLE, _HIP, _HEEL, _TOE = 12, 6, 13, 14
#: Offsets in ``p`` (the table above).
_G1, _G2, _G3, _IMPACT, _FRICTION, _CHECK, _EXACT, _PHASES = 39, 45, 51, 57, 58, 59, 60, 62
#: Law code of the super-twisting law, the one with internal states (``x[12:18]``).
_SUPER = 3.0


@_jit
def b7_nbase(p):
    """Guards before the force window's: 6 without contact checks, 9 without friction limit."""
    if p[_CHECK] == 0.0:
        return 6
    return 9 if math.isinf(p[_FRICTION]) else 11


@_jit
def b7_external(ph, x, p, u, fsum):
    """Add ``sum_k J_k' F_k`` of phase ``ph``'s active forces to ``u`` (plant; as
    ``hybrid.forces.generalized_force``) and their sum to ``fsum``; False if none."""
    base = _PHASES + 8 * ph
    na = int(p[base + 1])
    fsum[0] = 0.0
    fsum[1] = 0.0
    if na == 0:
        return False
    J = np.empty(180)
    copy_tuple(b7_jacobians_t(x, p[0:16]), J)
    for k in range(na):
        i = int(p[base + 2 + 3 * k])
        fx = p[base + 3 + 3 * k]
        fy = p[base + 4 + 3 * k]
        for c in range(6):
            u[c] += J[12 * i + c] * fx + J[12 * i + 6 + c] * fy
        fsum[0] += fx
        fsum[1] += fy
    return True


@_inline
def b7_smooth_power(s, a, e):
    if e == 0.0:
        return abs(s) ** a * (1.0 if s > 0 else (-1.0 if s < 0 else 0.0))
    return s * (s * s + e * e) ** (0.5 * (a - 1.0))


@_inline
def b7_smooth_sign(s, e):
    return s / math.sqrt(s * s + e * e)


@_inline
def b7_power_slope(s, a, e):
    if e == 0.0:
        return a * abs(s) ** (a - 1.0) if s != 0.0 else math.inf
    r = s * s + e * e
    return (a * s * s + e * e) * r ** (0.5 * (a - 3.0))


@_inline
def b7_sign_slope(s, e):
    return e * e / (s * s + e * e) ** 1.5


@_jit
def b7_law(p, x, y, dy, v, rate):
    """``v = law(y, dy, w)`` componentwise (``control.laws``), and for the
    super-twisting law the rates ``dw/dt`` of its states ``w = x[12:18]``."""
    code, a, e = p[36], p[37], p[38]
    for i in range(6):
        g1, g2 = p[_G1 + i], p[_G2 + i]
        if code == 0.0:
            v[i] = -g1 * b7_smooth_power(dy[i], a, e) - g2 * b7_smooth_power(y[i], a / (2.0 - a), e)
        elif code == 1.0:
            v[i] = -g1 * b7_smooth_sign(y[i], e) - g2 * b7_smooth_sign(dy[i], e)
        elif code == _SUPER:
            c = p[_G3 + i]
            sigma = dy[i] + c * y[i]
            v[i] = -c * dy[i] - g1 * b7_smooth_power(sigma, 0.5, e) + x[12 + i]
            rate[i] = -g2 * b7_smooth_sign(sigma, e)
        else:
            v[i] = -g1 * y[i] - g2 * dy[i]


@_jit
def b7_law_slopes(p, y, dy, sy, sdy, ry, rdy):
    """``dv_i/dy_i``, ``dv_i/ddy_i`` and, for the super-twisting law, the rate's
    ``dr_i/dy_i``, ``dr_i/ddy_i`` (``LawDerivatives``; ``v_w = 1``, ``r_w = 0``);
    False if not finite."""
    code, a, e = p[36], p[37], p[38]
    ok = True
    for i in range(6):
        g1, g2 = p[_G1 + i], p[_G2 + i]
        if code == 0.0:
            sy[i] = -g2 * b7_power_slope(y[i], a / (2.0 - a), e)
            sdy[i] = -g1 * b7_power_slope(dy[i], a, e)
        elif code == 1.0:
            sy[i] = -g1 * b7_sign_slope(y[i], e)
            sdy[i] = -g2 * b7_sign_slope(dy[i], e)
        elif code == _SUPER:
            c = p[_G3 + i]
            sigma = dy[i] + c * y[i]
            ps = g1 * b7_power_slope(sigma, 0.5, e)
            ss = g2 * b7_sign_slope(sigma, e)
            sy[i] = -ps * c
            sdy[i] = -c - ps
            ry[i] = -ss * c
            rdy[i] = -ss
        else:
            sy[i] = -g1
            sdy[i] = -g2
        if not (math.isfinite(sy[i]) and math.isfinite(sdy[i])):
            ok = False
    return ok


@_inline
def b7_law_states(p):
    """Number of law states after the 12 joint states (6 for super-twisting, else 0)."""
    return 6 if p[36] == _SUPER else 0


@_inline
def b7_dot6(a, o, x, k):
    """``a[o:o+6] . x[k:k+6]`` summed left to right, as the reference's Python floats."""
    acc = a[o] * x[k]
    for c in range(1, 6):
        acc += a[o + c] * x[k + c]
    return acc


@_jit
def b7_outputs(x, p, y, dy, Jr, br):
    """``WalkingOutputs.evaluate_floats`` on the controller model, operation for
    operation: ``y``, ``dy``, the first three rows ``Jr`` of ``J_h`` (the others are the
    unit rows ``e2, e3, e6``) and the first three entries ``br`` of ``dJ_h/dt dq``."""
    pc = p[16:32]
    k = np.empty(24)
    copy_tuple(b7_walking_t(x, x[6:12], pc), k)
    p5x, p5y, p3x = k[0], k[1], k[2]
    s, mu, d, delta = p[32], p[33], p[34], p[35]
    g = d * (1.0 - p5x * p5x / (s * s))
    dg = -2.0 * d * p5x / (s * s)
    ddg = -2.0 * d / (s * s)
    for c in range(6):
        Jr[0, c] = k[3 + c]
        Jr[1, c] = k[9 + c] - dg * k[3 + c]
        Jr[2, c] = k[15 + c]
    v5x = b7_dot6(k, 3, x, 6)
    y[0] = p5x - (s + delta)
    y[1] = p5y - g
    y[2] = p3x - mu * s
    y[3] = x[1]
    y[4] = x[2]
    y[5] = x[5]
    dy[0] = v5x
    dy[1] = b7_dot6(Jr[1], 0, x, 6)
    dy[2] = b7_dot6(Jr[2], 0, x, 6)
    dy[3] = x[7]
    dy[4] = x[8]
    dy[5] = x[11]
    br[0] = k[21]
    br[1] = k[22] - dg * k[21] - ddg * v5x * v5x
    br[2] = k[23]


@_inline
def b7_reduced_det(J, r0, r1, r2):
    """``outputs.reduced_determinant``: columns 1, 4, 5 of rows ``r0, r1, r2`` of ``J``."""
    a00, a01, a02 = J[r0, 0], J[r0, 3], J[r0, 4]
    a10, a11, a12 = J[r1, 0], J[r1, 3], J[r1, 4]
    a20, a21, a22 = J[r2, 0], J[r2, 3], J[r2, 4]
    return (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
            + a02 * (a10 * a21 - a11 * a20))


@_jit
def b7_commanded(p, v, Jr, br, ddq_c):
    """The accelerations ``J_h^-1 (v - dJ_h/dt dq)`` the linearization commands (eq. 17),
    by ``outputs.reduced_solve`` (Cramer's rule on the 3 x 3 system in ``ddq1, ddq4,
    ddq5``; ``ddq2, ddq3, ddq6`` are ``v4, v5, v6``); False where ``|det J_h|`` is at
    most ``1e-8 * 8 l1 l4 l5`` (``linearizing_torques``)."""
    pc = p[16:32]
    det = b7_reduced_det(Jr, 0, 1, 2)
    if not abs(det) > _SINGULAR * 8.0 * pc[1] * pc[4] * pc[5]:
        return False
    r3, r4, r5 = v[3], v[4], v[5]
    c0 = (v[0] - br[0]) - Jr[0, 1] * r3 - Jr[0, 2] * r4 - Jr[0, 5] * r5
    c1 = (v[1] - br[1]) - Jr[1, 1] * r3 - Jr[1, 2] * r4 - Jr[1, 5] * r5
    c2 = (v[2] - br[2]) - Jr[2, 1] * r3 - Jr[2, 2] * r4 - Jr[2, 5] * r5
    a00, a01, a02 = Jr[0, 0], Jr[0, 3], Jr[0, 4]
    a10, a11, a12 = Jr[1, 0], Jr[1, 3], Jr[1, 4]
    a20, a21, a22 = Jr[2, 0], Jr[2, 3], Jr[2, 4]
    m0 = a10 * a21 - a11 * a20
    m1 = a10 * a22 - a12 * a20
    m2 = a11 * a22 - a12 * a21
    ddq_c[0] = (c0 * m2 - a01 * (c1 * a22 - a12 * c2) + a02 * (c1 * a21 - a11 * c2)) / det
    ddq_c[1] = r3
    ddq_c[2] = r4
    ddq_c[3] = (a00 * (c1 * a22 - a12 * c2) - c0 * m1 + a02 * (a10 * c2 - c1 * a20)) / det
    ddq_c[4] = (a00 * (a11 * c2 - c1 * a21) - a01 * (a10 * c2 - c1 * a20) + c0 * m0) / det
    ddq_c[5] = r5
    return True


@_jit
def b7_torques_of(x, p, ddq, tau):
    """Joint torques ``A^-1 (B ddq + C dq + G)`` of the commanded accelerations ``ddq``
    on the controller model (the generated ``inverse_dynamics``, then the
    back-substitution of the bidiagonal ``A``, as ``ScalarClosedLoop.torques``)."""
    u = np.empty(6)
    copy_tuple(b7_inverse_t(x, ddq, p[16:32]), u)
    tau[5] = u[5]
    for r in range(4, 0, -1):
        tau[r] = tau[r + 1] + u[r]
    tau[0] = tau[1] + u[0]


@_jit
def b7_closed_loop(ph, x, p, tau, ddq, need_tau, rate):
    """Accelerations (and, with ``need_tau``, model error or an active force, the joint
    torques) of the closed loop at ``x`` in phase ``ph``, and the law states' rates
    (super-twisting); False where singular."""
    y = np.empty(6)
    dy = np.empty(6)
    v = np.empty(6)
    br = np.empty(3)
    Jr = np.empty((3, 6))
    b7_outputs(x, p, y, dy, Jr, br)
    b7_law(p, x, y, dy, v, rate)
    # The commanded accelerations are the plant's only for the exact model and no force.
    exact = p[_EXACT] != 0.0 and p[_PHASES + 8 * ph + 1] == 0.0
    return b7_respond(ph, x, p, v, Jr, br, tau, ddq, need_tau, exact)


@_jit
def b7_respond(ph, x, p, v, Jr, br, tau, ddq, need_tau, exact):
    """The closed loop's response to the auxiliary input ``v``: the commanded
    accelerations (eq. 17), the torques (eq. 18) with ``need_tau`` or unless ``exact``,
    and the accelerations (the commanded ones if ``exact``, else the plant's); False
    where ``J_h`` is singular (``Jr``, ``br``: ``b7_outputs``)."""
    ddq_c = np.empty(6)
    if not b7_commanded(p, v, Jr, br, ddq_c):
        return False
    if need_tau or not exact:
        b7_torques_of(x, p, ddq_c, tau)
    if exact:
        for j in range(6):
            ddq[j] = ddq_c[j]
    else:
        b7_plant(ph, x, p, tau, ddq)
    return True


@_jit
def b7_plant(ph, x, p, tau, ddq):
    """``ddq = B^-1 (A tau + sum J' F - C dq - G)`` on the plant (eq. 3)."""
    u = np.empty(6)
    for i in range(5):
        u[i] = tau[i] - tau[i + 1]
    u[5] = tau[5]
    fsum = np.empty(2)
    b7_external(ph, x, p, u, fsum)
    copy_tuple(b7_forward_t(x, u, p[0:16]), ddq)


@_jit
def rhs(ph, t, x, p, out):
    tau = np.empty(6)
    ddq = np.empty(6)
    rate = np.empty(6)
    ok = b7_closed_loop(ph, x, p, tau, ddq, False, rate)
    for j in range(6):
        out[j] = x[6 + j]
        out[6 + j] = ddq[j] if ok else np.nan
    for j in range(b7_law_states(p)):
        out[12 + j] = rate[j] if ok else np.nan


@_jit
def b7_linearized_field(ph, x, p, x0, y0, dy0, v0, r0, sl, out):
    """The closed loop with the law replaced by its tangent at ``x0`` (outputs ``y0``,
    ``dy0``, law ``v0`` and rates ``r0`` there; slopes ``sl`` rows ``v_y, v_dy, r_y,
    r_dy``), as ``LawDerivatives.linearized``."""
    y = np.empty(6)
    dy = np.empty(6)
    v = np.empty(6)
    br = np.empty(3)
    Jr = np.empty((3, 6))
    tau = np.empty(6)
    ddq = np.empty(6)
    b7_outputs(x, p, y, dy, Jr, br)
    nw = b7_law_states(p)
    for i in range(6):
        v[i] = v0[i] + sl[0, i] * (y[i] - y0[i]) + sl[1, i] * (dy[i] - dy0[i])
        if nw:
            v[i] = v[i] + (x[12 + i] - x0[12 + i])  # v_w = 1
    # Through the plant's forward dynamics, as the reference's Jacobian.
    ok = b7_respond(ph, x, p, v, Jr, br, tau, ddq, True, False)
    for j in range(6):
        out[j] = x[6 + j]
        out[6 + j] = ddq[j] if ok else np.nan
    for i in range(nw):  # r_w = 0
        r = r0[i] + sl[2, i] * (y[i] - y0[i]) + sl[3, i] * (dy[i] - dy0[i])
        out[12 + i] = r if ok else np.nan


@_jit
def jac(ph, t, x, p, out):
    """``df/dx`` (row-major ``n x n``, ``n = 12`` plus the law states): a central
    difference (step ``eps^(1/3) max(1, |x_j|)``) of the vector field with the law
    linearized at ``x``, as ``Biped7.hybrid_system``'s Jacobian; of the full field
    where the law's slope is not finite."""
    n = 12 + b7_law_states(p)
    y0 = np.empty(6)
    dy0 = np.empty(6)
    v0 = np.empty(6)
    r0 = np.zeros(6)
    sl = np.zeros((4, 6))
    br = np.empty(3)
    Jr = np.empty((3, 6))
    b7_outputs(x, p, y0, dy0, Jr, br)
    b7_law(p, x, y0, dy0, v0, r0)
    lin = b7_law_slopes(p, y0, dy0, sl[0], sl[1], sl[2], sl[3])
    xw = np.empty(n)
    fp = np.empty(n)
    fm = np.empty(n)
    for j in range(n):
        xw[j] = x[j]
    for j in range(n):
        h = _FD_STEP * max(1.0, abs(x[j]))
        xw[j] = x[j] + h
        if lin:
            b7_linearized_field(ph, xw, p, x, y0, dy0, v0, r0, sl, fp)
        else:
            rhs(ph, t, xw, p, fp)
        xw[j] = x[j] - h
        if lin:
            b7_linearized_field(ph, xw, p, x, y0, dy0, v0, r0, sl, fm)
        else:
            rhs(ph, t, xw, p, fm)
        xw[j] = x[j]
        for r in range(n):
            out[n * r + j] = (fp[r] - fm[r]) / (2.0 * h)


@_jit
def b7_decoupling(x, p):
    """``WalkingOutputs.determinant`` on the controller model: the reduced determinant
    of the generated ``walking_jacobian`` rows (the parabola's slope adds a multiple of
    row 1 to row 2, no effect on it)."""
    k = np.empty(18)
    copy_tuple(b7_walking_jacobian_t(x, p[16:32]), k)
    J = k.reshape((3, 6))
    return b7_reduced_det(J, 0, 1, 2)


@_jit
def b7_margins(ph, x, p, tau, ddq, out):
    """``Biped7.contact_margins`` of the ground reaction (eq. 14, less the active
    external forces) and the ankle torque."""
    pp = p[0:16]
    mom = np.empty(14)
    copy_tuple(b7_momentum_t(x, x[6:12], pp), mom)
    rx = mom[12]
    ry = mom[13]
    for c in range(6):
        rx += mom[c] * ddq[c]
        ry += mom[6 + c] * ddq[c]
    total = pp[7] + pp[8] + pp[9] + pp[10] + pp[11] + pp[12] + pp[13]
    ry += total * pp[15]
    base = _PHASES + 8 * ph
    for k in range(int(p[base + 1])):
        rx -= p[base + 3 + 3 * k]
        ry -= p[base + 4 + 3 * k]
    t1 = tau[0]
    mu = p[_FRICTION]
    out[0] = ry
    out[1] = pp[0] * ry - t1
    out[2] = pp[0] * ry + t1
    if math.isinf(mu):
        out[3] = math.inf
        out[4] = math.inf
    else:
        out[3] = mu * ry - rx
        out[4] = mu * ry + rx


@_jit
def b7_contact(ph, x, p, out):
    tau = np.empty(6)
    ddq = np.empty(6)
    rate = np.empty(6)
    if not b7_closed_loop(ph, x, p, tau, ddq, True, rate):
        for k in range(5):
            out[k] = np.nan
        return
    b7_margins(ph, x, p, tau, ddq, out)


@_jit
def guards(ph, t, x, p, out):
    pts = np.empty(30)
    copy_tuple(b7_points_t(x, p[0:16]), pts)
    out[0] = pts[2 * _ANKLE + 1]
    out[1] = pts[2 * _ANKLE + 1]
    out[2] = pts[2 * _HEEL + 1] + _PENETRATION
    out[3] = pts[2 * _TOE + 1] + _PENETRATION
    out[4] = pts[2 * _HIP + 1] - (p[1] + p[2])
    out[5] = b7_decoupling(x, p)
    if p[_CHECK] != 0.0:
        m = np.empty(5)
        b7_contact(ph, x, p, m)
        for k in range(5):
            out[6 + k] = m[k]
    t_hi = p[_PHASES + 8 * ph]
    if not math.isinf(t_hi):
        out[b7_nbase(p)] = t - t_hi


@_jit
def guard(ph, i, t, x, p):
    if i <= 4:
        pts = np.empty(30)
        copy_tuple(b7_points_t(x, p[0:16]), pts)
        if i <= 1:
            return pts[2 * _ANKLE + 1]
        if i == 2:
            return pts[2 * _HEEL + 1] + _PENETRATION
        if i == 3:
            return pts[2 * _TOE + 1] + _PENETRATION
        return pts[2 * _HIP + 1] - (p[1] + p[2])
    if i == 5:
        return b7_decoupling(x, p)
    if i == b7_nbase(p):
        return t - p[_PHASES + 8 * ph]
    m = np.empty(5)
    b7_contact(ph, x, p, m)
    return m[i - 6]


@_jit
def armed(ph, i, t, x, p):
    # Touchdown in front of the support ankle; the same descent behind it is a scuff;
    # a force window's end is always armed (``hybrid.forces.window_guard``).
    if i > 1:
        return True
    pts = np.empty(30)
    copy_tuple(b7_points_t(x, p[0:16]), pts)
    ax = pts[2 * _ANKLE]
    if i == 0:
        return ax > 0.0
    return ax <= 0.0


@_inline
def embed(ph, x, out):
    # The run's layout is the phase's (with the law states): the binding crops it.
    for j in range(out.shape[0]):
        out[j] = x[j]


@_jit
def reset(ph, i, t, x, p, x_plus, impulse):
    """``Biped7.heel_strike`` then the contact check at the start of the next step (codes
    1-5); at a force window's end the identity and the contact check with the next
    window's forces (code 5)."""
    nw = b7_law_states(p)
    if i != 0:
        for j in range(12 + nw):
            x_plus[j] = x[j]
        for k in range(6):
            impulse[k] = 0.0
        return b7_contact_code(ph + 1, x_plus, p)
    pp = p[0:16]
    l0, l6 = pp[0], pp[6]
    # The free impact (old support foot floating) is always needed: it says whether
    # the old foot lifts off.
    qe = np.zeros(7)
    for j in range(6):
        qe[1 + j] = x[j]
    fl = np.empty(99)
    copy_tuple(b7_floating_t(qe, pp), fl)
    flat = np.zeros(108)
    for k in range(99):
        flat[k] = fl[k]
    flat[99 + 6] = 1.0
    dqe = np.zeros(9)
    for j in range(6):
        dqe[1 + j] = x[6 + j]
    free = np.empty(12)
    if plastic_impact(flat, 9, 3, dqe, free) == 0.0:
        return b7_singular_impact(x_plus, impulse)
    new = np.empty(3)
    if p[_IMPACT] == 0.0:
        B = np.empty(36)
        J = np.empty(180)
        copy_tuple(b7_mass_t(x, pp), B)
        copy_tuple(b7_jacobians_t(x, pp), J)
        fp = np.zeros(54)
        for k in range(36):
            fp[k] = B[k]
        for k in range(12):
            fp[36 + k] = J[12 * _ANKLE + k]
        fp[48 + 5] = 1.0
        sol = np.empty(9)
        if plastic_impact(fp, 6, 3, x[6:12], sol) == 0.0:
            return b7_singular_impact(x_plus, impulse)
        for k in range(3):
            new[k] = sol[6 + k]
        # The impulse that holds the old foot: rows 7, 8, 0 of the free-foot balance.
        delta = np.zeros(9)
        for j in range(6):
            delta[1 + j] = sol[j] - x[6 + j]
        r = np.empty(9)
        for a in range(9):
            acc = 0.0
            for c in range(9):
                acc += fl[9 * a + c] * delta[c]
            r[a] = acc - fl[81 + a] * new[0] - fl[90 + a] * new[1]
        r[6] -= new[2]
        for k in range(3):
            impulse[k] = new[k]
        impulse[3] = r[7]
        impulse[4] = r[8]
        impulse[5] = r[0]
        for j in range(5):
            x_plus[j] = x[4 - j]
            x_plus[6 + j] = sol[4 - j]
        x_plus[5] = 0.0
        x_plus[11] = 0.0
    else:
        for k in range(3):
            new[k] = free[9 + k]
            impulse[k] = new[k]
            impulse[3 + k] = 0.0
        for j in range(5):
            x_plus[j] = x[4 - j]
            x_plus[6 + j] = free[5 - j]
        x_plus[5] = 0.0
        x_plus[11] = free[0]
    for j in range(nw):  # every step starts with the law states at 0
        x_plus[12 + j] = 0.0
    lift_heel = free[8] - l0 * free[0]
    lift_toe = free[8] + l0 * free[0]
    if new[1] <= 0.0:
        return 1
    if abs(new[2]) > l6 * new[1]:
        return 2
    if l6 * abs(math.sin(x[5])) > _PENETRATION:
        return 3
    if min(lift_heel, lift_toe) <= 0.0:
        return 4
    return b7_contact_code(ph, x_plus, p)


@_jit
def b7_singular_impact(x_plus, impulse):
    """Code 6, ``Biped7.heel_strike``'s singular impact matrix: NaN state and impulse."""
    for j in range(x_plus.shape[0]):
        x_plus[j] = np.nan
    for k in range(6):
        impulse[k] = np.nan
    return 6


@_jit
def b7_contact_code(ph, x, p):
    """5 if the contact is invalid at ``x`` in phase ``ph`` (with contact checks), else 0."""
    if p[_CHECK] != 0.0:
        m = np.empty(5)
        b7_contact(ph, x, p, m)
        for k in range(5):
            if not m[k] >= 0.0:  # also NaN (singular decoupling), as np.min(m) >= 0
                return 5
    return 0


PTAB = np.array([[12, 11]])
