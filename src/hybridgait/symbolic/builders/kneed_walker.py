"""Passive kneed walker of Roa, Villegas and Garzon-Alvarado (2007), normalized.

Three links: the stance leg (angle ``th1``), the swing thigh (``th2``) and the swing
shank (``th3``), point feet, a hip point mass ``mc`` and point masses on the links.
Every angle is measured counter-clockwise from the slope normal and is the
direction of the link from its lower end to its upper end (library convention):
``hip = l1 (-sin th1, cos th1)``, ``knee = hip + l2 (sin th2, -cos th2)``,
``foot = knee + l3 (sin th3, -cos th3)``.

Normalization of the paper (eqs. 3-6): masses in units of the leg mass ``m1``,
lengths in units of ``a1`` (distance of the leg's centre of mass from the foot),
time in units of ``sqrt(a1/g)`` (so ``g = 1``), energy in ``m1 g a1``.  The
parameters are ``mu = mc/m1``, ``mu1 = m2/m1``, ``mu2 = m3/m1``, ``beta = b1/a1``,
``beta1 = a2/a1``, ``beta2 = b2/a1``, ``beta3 = b3/a1`` and the slope ``gamma``;
``l1 = 1 + beta``, ``l2 = beta1 + beta2``, ``l3 = l1 - l2`` and the shank mass sits
at ``a3 = l3 - beta3`` from the foot.  The symmetry constraints of eq. (5)
(``mu1 + mu2 = 1``, ``beta = mu1 beta2 + mu2 (l2 + beta3)``) are *not* substituted
here, so that the matrices can be compared with the printed ones term by term; the
runtime model enforces them.

Two variants of the stance leg (prefix ``lumped_`` / ``segmented_``):

* ``lumped``: the paper's model, the stance leg a single point mass ``m1`` at
  ``a1`` from the foot; its heel strike is the compass-gait momentum balance with
  both legs lumped (``lumped_heel_*``, the paper's ``Q+/Q-``).
* ``segmented``: the stance leg a rigid link carrying the thigh mass at ``b2``
  from the hip and the shank mass at ``a3`` from the foot, like the swing leg; every
  impact is an exact plastic impact on the floating-base model.

For each variant, ``*_unlocked_*`` is the 3-DOF phase ``(th1, th2, th3)`` and
``*_locked_*`` the 2-DOF phase after knee strike in reduced coordinates
``(th1, th2)`` with ``th3 = th2``.
"""
import sympy as sp

from ..codegen import Function, ModelSpec, derivative_function, impact_function, standard_functions
from ..impact import linear_map, momentum_balance
from ..mechanics import PlanarSystem

th1, th2, th3 = sp.symbols("th1 th2 th3", real=True)
mu, mu1, mu2, beta, beta1, beta2, beta3 = sp.symbols(
    "mu mu1 mu2 beta beta1 beta2 beta3", real=True, positive=True)
gamma = sp.Symbol("gamma", real=True)
PARAMS = [mu, mu1, mu2, beta, beta1, beta2, beta3, gamma]
VARIANTS = ("lumped", "segmented")

L1 = 1 + beta
L2 = beta1 + beta2
L3 = L1 - L2
A3 = L3 - beta3


def e(th):
    """Unit vector of a link from its lower end to its upper end."""
    return sp.Matrix([-sp.sin(th), sp.cos(th)])


def _stance_masses(s, stance):
    hip = L1 * e(th1)
    s.add_point_mass("hip", mu, hip)
    if stance == "lumped":
        s.add_point_mass("stance_leg", 1, e(th1))
    else:
        s.add_point_mass("stance_thigh", mu1, hip - beta2 * e(th1))
        s.add_point_mass("stance_shank", mu2, A3 * e(th1))
    return hip


def unlocked_system(stance):
    """The 3-DOF phase: stance leg, free swing thigh and swing shank."""
    s = PlanarSystem(f"kneed walker ({stance} stance leg), knee unlocked", [th1, th2, th3],
                     PARAMS, gravity=1, slope=gamma)
    hip = _stance_masses(s, stance)
    knee = hip - L2 * e(th2)
    foot = knee - L3 * e(th3)
    s.add_point_mass("swing_thigh", mu1, hip - beta2 * e(th2))
    s.add_point_mass("swing_shank", mu2, knee - beta3 * e(th3))
    s.add_point("stance_foot", sp.zeros(2, 1))
    s.add_point("hip", hip)
    s.add_point("swing_knee", knee)
    s.add_point("swing_foot", foot)
    return s


def locked_system(stance):
    """The 2-DOF phase after knee strike: the swing leg rigid at ``th2`` (= th3)."""
    s = PlanarSystem(f"kneed walker ({stance} stance leg), knee locked", [th1, th2], PARAMS,
                     gravity=1, slope=gamma)
    hip = _stance_masses(s, stance)
    knee = hip - L2 * e(th2)
    s.add_point_mass("swing_thigh", mu1, hip - beta2 * e(th2))
    s.add_point_mass("swing_shank", mu2, knee - beta3 * e(th2))
    s.add_point("stance_foot", sp.zeros(2, 1))
    s.add_point("hip", hip)
    s.add_point("swing_knee", knee)
    s.add_point("swing_foot", knee - L3 * e(th2))
    return s


def lumped_compass_system():
    """The compass gait the paper's Q+/Q- describe: each leg one point mass m1 = 1 at a1 = 1
    from its foot (b1 = beta from the hip), hip mass mu."""
    s = PlanarSystem("kneed walker heel strike (both legs lumped)", [th1, th2], PARAMS,
                     gravity=1, slope=gamma)
    hip = L1 * e(th1)
    s.add_point_mass("hip", mu, hip)
    s.add_point_mass("stance_leg", 1, e(th1))
    s.add_point_mass("swing_leg", 1, hip - beta * e(th2))
    s.add_point("stance_foot", sp.zeros(2, 1))
    s.add_point("hip", hip)
    s.add_point("swing_foot", hip - L1 * e(th2))
    return s


def lumped_heel_matrices():
    """``(A, Q+, Q-)`` of the lumped heel strike, rates ``(dth_st, dth_sw)`` before and after
    relabelling: whole walker about the new stance foot, trailing leg about the hip."""
    s = lumped_compass_system()
    post = list(sp.symbols("dth1_p dth2_p", real=True))
    rows = momentum_balance(
        s, [1, 0],
        [("swing_foot", None, "stance_foot", None),
         ("hip", ["stance_leg"], "hip", ["swing_leg"])], post)
    return linear_map(rows, s.dq, post)


def contact_function(s, name):
    """Ground reaction at the (pinned) stance foot, ``F = sum m a - sum m g``.

    Takes the state ``x`` and the accelerations ``a`` (from the phase's ``rhs``) and
    returns ``(F_t, F_n)``: tangential (along +x, downhill) and normal components in
    the slope frame, in units of ``m1 g``.
    """
    q, dq = sp.Matrix(s.q), sp.Matrix(s.dq)
    acc = [sp.Symbol(f"a{i}", real=True) for i in range(s.n)]
    F = sp.zeros(2, 1)
    for pm in s.point_masses:
        J = pm.position.jacobian(q)
        jd = (J * dq).jacobian(q) * dq
        F += pm.mass * (J * sp.Matrix(acc) + jd)
        F += pm.mass * sp.Matrix([-sp.sin(gamma), sp.cos(gamma)])
    return Function(name, [("x", s.q + s.dq), ("a", acc), ("p", PARAMS)],
                    [sp.expand(F[0]), sp.expand(F[1])],
                    f"Ground reaction (F_t, F_n) at the stance foot of {s.name}, units m1 g; "
                    "a = the accelerations ddq.")


def point_velocity_function(s, point, name):
    """Velocity (slope frame) of a named point, ``J(q) dq``."""
    v = s.point_jacobian(point) * sp.Matrix(s.dq)
    return Function(name, [("x", s.q + s.dq), ("p", PARAMS)], [v[0], v[1]],
                    f"Velocity (vx, vy) of {point!r} of {s.name}, units sqrt(g a1).")


def knee_torque_function(unlocked, name):
    """Torque of the knee stop on the shank in the locked phase.

    In the unlocked coordinates the lock is the holonomic constraint
    ``c = th3 - th2 = 0`` with generalized force ``J' tau``, ``J = dc/dq = (0, -1, 1)``;
    ``tau`` is the torque on the shank (counter-clockwise positive, the thigh gets
    ``-tau``).  With the locked motion ``(th1, th2, th2)`` and its accelerations
    ``(a1, a2, a2)``, ``tau`` is the third row of ``M ddq + h + G``.  The stop can only
    push the shank back into flexion, so a locked knee needs ``tau <= 0``.
    """
    M, h, G = unlocked.mass_matrix, unlocked.coriolis, unlocked.gravity_vector
    x = [th1, th2, sp.Symbol("dth1", real=True), sp.Symbol("dth2", real=True)]
    a = [sp.Symbol("a0", real=True), sp.Symbol("a1", real=True)]
    dd = [a[0], a[1], a[1]]
    row = sum(M[2, j] * dd[j] for j in range(3)) + h[2] + G[2]
    sub = {th3: th2, sp.Symbol("dth3", real=True): x[3]}
    return Function(name, [("x", x), ("a", a), ("p", PARAMS)], [sp.expand(row.xreplace(sub))],
                    "Knee-stop torque tau on the shank (units m1 g a1) in the locked phase, "
                    "x = (th1, th2, dth1, dth2), a = (ddth1, ddth2); the lock holds while tau <= 0.")


def build():
    fns = []
    for v in VARIANTS:
        un, lo = unlocked_system(v), locked_system(v)
        fns += standard_functions(un, prefix=f"{v}_unlocked_", forced=False)
        fns += standard_functions(lo, prefix=f"{v}_locked_", forced=False)
        knee = impact_function(
            un, f"{v}_unlocked_impact_knee", "stance_foot", extra_constraints=[th3 - th2],
            doc=f"(Me, J) of the knee strike of {un.name}: the stance foot kept on the ground "
                "and the knee locked (th3 - th2 = 0); Me is 5 x 5, J is 3 x 5, flattened.")
        heel = impact_function(
            lo, f"{v}_locked_impact_heel", "swing_foot",
            doc=f"(Me, J) of the heel strike of {lo.name} (swing knee kept locked): Me is 4 x 4, "
                "J is 2 x 4, flattened.")
        fns += [knee, derivative_function(knee, knee.name + "_dq", un.q),
                heel, derivative_function(heel, heel.name + "_dq", lo.q)]
        fns.append(contact_function(un, f"{v}_unlocked_contact"))
        fns.append(contact_function(lo, f"{v}_locked_contact"))
        fns.append(point_velocity_function(un, "swing_foot", f"{v}_unlocked_swing_foot_velocity"))
        fns.append(knee_torque_function(un, f"{v}_knee_torque"))
    A, Qp, Qm = lumped_heel_matrices()
    cg = lumped_compass_system()
    heel_map = Function("lumped_heel_map", [("q", cg.q), ("p", PARAMS)], list(A),
                        "Heel-strike rate map A(q-) of the lumped legs (2 x 2, row-major): "
                        "(dth1+, dth2+) = A (dth1-, dth2-) after relabelling; Q+^-1 Q-.")
    fns += [heel_map, derivative_function(heel_map, "lumped_heel_map_dq", cg.q)]
    fns.append(Function("lumped_heel_Q", [("q", cg.q), ("p", PARAMS)], list(Qp) + list(Qm),
                        "(Q+, Q-) of the lumped heel strike (each 2 x 2, row-major), units m1 a1^2: "
                        "Q+ (dth1+, dth2+) = Q- (dth1-, dth2-)."))
    fns.append(Function("lumped_heel_energy", [("x", cg.q + cg.dq), ("p", PARAMS)],
                        [cg.kinetic_energy],
                        "Kinetic energy of the lumped compass gait the heel-strike map assumes."))
    return ModelSpec(
        name="kneed_walker",
        doc=__doc__ + "\nFull state x = (th1, th2, th3, dth1, dth2, dth3); locked phase "
                      "(th1, th2, dth1, dth2).",
        parameters=PARAMS,
        constants={"STATE": ("th1", "th2", "th3", "dth1", "dth2", "dth3"),
                   "LOCKED_STATE": ("th1", "th2", "dth1", "dth2"),
                   "POINTS": ("stance_foot", "hip", "swing_knee", "swing_foot"),
                   "VARIANTS": VARIANTS},
        functions=fns,
        sources=[__file__],
        # Three absolute angles in pairwise differences: 4 sin-cos pairs instead of 9
        # calls per right-hand side (docs/performance.md).
        expand_angle_sums=True,
    )
