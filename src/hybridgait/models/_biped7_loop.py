"""The 7-link biped's hybrid system: the plant closed by a controller, pushed by forces.

:meth:`hybridgait.models.Biped7.hybrid_system` builds one :class:`ClosedLoop` and asks
it for the :class:`~hybridgait.hybrid.HybridSystem`.  The pieces, in the order the
hybrid system uses them:

- the vector field of each phase (:meth:`ClosedLoop.rhs`) and its Jacobian
  (:meth:`ClosedLoop.jacobian`);
- the guards: touchdown, scuffs and falls (:meth:`ClosedLoop.step_guards`), and the
  support foot's contact conditions (:meth:`ClosedLoop.contact_guards`);
- the resets: heel strike, and the identity at each force-window edge;
- the recorded signals (torques, ground reaction, centre of pressure, power).

A phase is one force window (``hybridgait.hybrid.forces.force_windows``): the phase is
split at every edge of an external force's window, so the integrator never steps
across a discontinuity of the force.  Units are SI (m, kg, s, N, N m).
"""
from __future__ import annotations

import math

import numpy as np

from ..hybrid import Guard, HybridSystem, Phase, ResetResult, Transition
from ..hybrid.forces import force_windows, generalized_force, window_guard
from ._generated import biped7 as gen
from .biped7 import _LAW_STATE_CACHE, _PIDX, ACTUATION, FOOT_PENETRATION, STATE


class ClosedLoop:
    """One closed-loop hybrid system of a :class:`~hybridgait.models.Biped7`.

    ``controller`` provides ``torques(t, x, w)`` (N m, ``biped7.TORQUES`` order) and
    ``n_states`` (the law's own states ``w``), and optionally ``decoupling_determinant``,
    ``scalar_closed_loop``, ``linearized_law``, ``state_rate`` and ``output_signals``
    (see :class:`hybridgait.control.TwistingWalkingController`); ``None`` leaves the
    joints passive.  ``disturbances`` are
    :class:`~hybridgait.hybrid.forces.ExternalForce` objects.  The inputs are checked by
    :meth:`Biped7.hybrid_system`.
    """

    def __init__(self, biped, controller, disturbances):
        self.biped = biped
        self.controller = controller
        self.disturbances = tuple(disturbances)
        self.windows = force_windows(self.disturbances)
        #: The external forces active in each phase, by phase name.
        self.active = {self.phase_name(w.index): w.active for w in self.windows}
        self.nw = 0 if controller is None else int(controller.n_states)
        self.names = STATE + tuple(f"w{i + 1}" for i in range(self.nw))
        # The closed loop in Python floats (the default law and outputs), for phases
        # without external forces (``docs/biped7.md``).  With the controller model
        # equal to the plant, the accelerations are the commanded ones and the torques
        # are computed only for the contact guards and signals.
        self.scalar = None
        if controller is not None and not self.nw and hasattr(controller, "scalar_closed_loop"):
            self.scalar = controller.scalar_closed_loop(biped)
        # The last scalar evaluation (replaced whole): state bytes, state list, torques
        # (None until needed when the plant's accelerations are the commanded ones),
        # plant accelerations.
        self._last = (None, None, None, None)
        # Law states of recorded samples, keyed by the bytes of their 12-state.
        self._law_states = {}

    # -- vector field ------------------------------------------------------------------
    def torques(self, t, x, w):
        """Joint torques (N m) at time ``t`` (s), 12-state ``x`` and law state ``w``."""
        if self.controller is None:
            return np.zeros(6)
        return self.controller.torques(t, x, w)

    def _scalar_terms(self, xa, torques):
        """``(key, state list, torques or None, accelerations)`` of the scalar closed loop
        at ``xa``.  The right-hand side keeps the terms of its last call, which is the
        accepted state a step's guards are evaluated at (DOP853's last stage), so the
        contact guards do not evaluate the closed loop again."""
        scalar = self.scalar
        entry = self._last
        key = xa.tobytes()
        if entry[0] != key:
            xl = xa.tolist()
            ddq = scalar.commanded(xl)
            tau = None
            if torques or not scalar.exact:
                tau = scalar.torques(xl, ddq)
                if not scalar.exact:
                    ddq = scalar.accelerations(xl, tau)
            self._last = entry = (key, xl, tau, ddq)
        elif torques and entry[2] is None:
            self._last = entry = (key, entry[1], scalar.torques(entry[1], entry[3]), entry[3])
        return entry

    def _field(self, active, law):
        """The vector field ``f(t, xa)`` with the joint torques and law-state rates from
        ``law(t, x, w) -> (tau, w_rate)`` and the external forces ``active``."""
        biped, nw, fd, p = self.biped, self.nw, gen.forward_dynamics, self.biped.p

        def f(t, xa):
            x, w = xa[:12], xa[12:]
            tau, w_rate = law(t, x, w)
            u = ACTUATION @ tau
            if active:
                u = u + generalized_force(active, biped.point_jacobian, x)
            out = np.empty(12 + nw)
            out[:6] = x[6:12]
            out[6:12] = fd(x.tolist(), u.tolist(), p)
            if nw:
                out[12:] = w_rate
            return out
        return f

    def rhs(self, active):
        """The right-hand side ``f(t, xa)`` of the phase with external forces ``active``."""
        if self.scalar is not None and not active:
            terms = self._scalar_terms

            def rhs(t, xa):
                _, xl, _, ddq = terms(xa, False)
                return (*xl[6:12], *ddq)
            return rhs

        controller, torques = self.controller, self.torques
        if self.nw:
            return self._field(active, lambda t, x, w: (torques(t, x, w), controller.state_rate(t, x, w)))
        return self._field(active, lambda t, x, w: (torques(t, x, w), None))

    def jacobian(self, active):
        """``df/dx`` of the closed loop, or ``None`` without a linearizable law: a central
        difference of the vector field with the law linearized at the state
        (``controller.linearized_law``), so the law's slope inside its smoothing layer
        is exact (see ``docs/biped7.md``)."""
        controller = self.controller
        if controller is None or not hasattr(controller, "linearized_law"):
            return None
        from ..analysis.jacobian import fd_jacobian

        full = self.rhs(active)

        def jac(t, xa):
            xa = np.asarray(xa, float)
            lin = controller.linearized_law(xa[:12], xa[12:])
            f = full if lin is None else self._field(active, lambda t, x, w: lin(x, w))
            return fd_jacobian(lambda z: f(t, z), xa)
        return jac

    def contact(self, t, xa, active):
        """Joint torques (N m) and the support foot's ground reaction (N) at ``xa``."""
        biped = self.biped
        if self.scalar is not None and not active:
            _, _, tau, ddq = self._scalar_terms(np.ascontiguousarray(xa, float), True)
            return np.array(tau), biped.ground_reaction(xa, ddq)
        x, w = xa[:12], xa[12:]
        tau = self.torques(t, x, w)
        u = ACTUATION @ tau
        ext = np.zeros(2)
        if active:
            u = u + generalized_force(active, biped.point_jacobian, x)
            ext = sum((np.asarray(f.force) for f in active), np.zeros(2))
        ddq = np.array(gen.forward_dynamics(x.tolist(), u.tolist(), biped.p))
        return tau, biped.ground_reaction(x, ddq, ext)

    # -- guards --------------------------------------------------------------------------
    def step_guards(self):
        """Touchdown, scuffs, the fall and (with a controller) the decoupling singularity."""
        p = self.biped.p
        i5 = _PIDX["swing_ankle"]

        def ankle(x):
            c = gen.points(x[:6].tolist(), p)
            return c[2 * i5], c[2 * i5 + 1]

        def point_height(name):
            i = _PIDX[name]
            return lambda t, xa: gen.points(xa[:6].tolist(), p)[2 * i + 1] + FOOT_PENETRATION

        leg = 2 * (self.biped.l1 + self.biped.l2)
        guards = [
            # The swing ankle starts every step on the ground (height exactly 0, the
            # old support ankle): the touchdown is the descent through 0 *in front of*
            # the support ankle; the same descent behind it is a scuff.
            Guard("heel_strike", lambda t, xa: ankle(xa)[1], direction=-1,
                  armed=lambda t, xa: ankle(xa)[0] > 0.0, reason="swing foot touchdown"),
            Guard("scuff", lambda t, xa: ankle(xa)[1], direction=-1, kind="invalid",
                  armed=lambda t, xa: ankle(xa)[0] <= 0.0,
                  reason="swing ankle hits the ground behind the support ankle (scuffing)"),
            Guard("swing_heel", point_height("swing_heel"), direction=-1, kind="invalid",
                  reason=f"swing heel more than {FOOT_PENETRATION * 1e3:g} mm below the ground"),
            Guard("swing_toe", point_height("swing_toe"), direction=-1, kind="invalid",
                  reason=f"swing toe more than {FOOT_PENETRATION * 1e3:g} mm below the ground"),
            Guard("fall", lambda t, xa: gen.points(xa[:6].tolist(), p)[2 * _PIDX["hip"] + 1] - 0.5 * leg,
                  direction=-1, kind="fall", reason="fell (hip below half the leg length)"),
        ]
        controller = self.controller
        if controller is not None:
            guards.append(Guard(
                "decoupling", lambda t, xa: controller.decoupling_determinant(xa[:12]), direction=0,
                kind="invalid", reason="decoupling matrix singular (det J_h = 0: swing knee straight "
                                       "or support shank horizontal)"))
        return guards

    def contact_guards(self, active):
        """The support foot's contact conditions as guards (none without ``check_contact``):
        lift-off, the centre of pressure past the toe or heel, and slipping."""
        biped = self.biped
        if not biped.check_contact:
            return []
        cache = {}

        def margins(t, xa):
            key = (t, xa.tobytes())
            if key not in cache:
                cache.clear()
                tau, R = self.contact(t, xa, active)
                cache[key] = biped.contact_margins(tau[0], R)
            return cache[key]

        out = [
            Guard("lift_off", lambda t, xa: margins(t, xa)[0], direction=-1, kind="invalid",
                  reason="vertical ground reaction turned negative (the support foot lifts)"),
            Guard("cop_toe", lambda t, xa: margins(t, xa)[1], direction=-1, kind="invalid",
                  reason=f"centre of pressure beyond the toe (> l0 = {biped.l0:g} m): the foot rotates"),
            Guard("cop_heel", lambda t, xa: margins(t, xa)[2], direction=-1, kind="invalid",
                  reason="centre of pressure behind the heel (< -l0): the foot rotates"),
        ]
        if math.isfinite(biped.friction):
            out += [Guard("slip_back", lambda t, xa: margins(t, xa)[3], direction=-1, kind="invalid",
                          reason="ground reaction outside the friction cone (slips)"),
                    Guard("slip_forward", lambda t, xa: margins(t, xa)[4], direction=-1,
                          kind="invalid", reason="ground reaction outside the friction cone (slips)")]
        return out

    def contact_ok(self, t, xa, active):
        """``(ok, reason)``: whether the contact conditions hold at the start of a phase."""
        biped = self.biped
        if not biped.check_contact:
            return True, ""
        tau, R = self.contact(t, xa, active)
        if np.min(biped.contact_margins(tau[0], R)) >= 0:
            return True, ""
        return False, (f"contact invalid at the start of a phase: R = ({R[0]:.4g}, {R[1]:.4g}) N, "
                       f"CoP = {tau[0] / R[1]:+.4f} m")

    def start_check(self, t0, x_phase, phase):
        """``(ok, reason)``: the contact conditions at a run's start state (the guards
        only see them being crossed), under the forces active in ``phase``."""
        return self.contact_ok(t0, np.asarray(x_phase, float), self.active[phase])

    # -- resets --------------------------------------------------------------------------
    def heel_strike(self, active):
        """The touchdown reset into a phase with external forces ``active``: the biped's
        impact map, law states zeroed, and the new phase's contact checked."""
        def reset(t, xa):
            r = self.biped.heel_strike(xa[:12])
            state = np.concatenate([r.state, np.zeros(self.nw)])
            ok, reason = r.ok, r.reason
            if ok:
                ok, reason = self.contact_ok(t, state, active)
            return ResetResult(state, r.impulse, ok, reason)
        return reset

    def window_edge(self, active):
        """The identity at a force-window edge, checking the next window's contact."""
        def edge(t, xa):
            ok, reason = self.contact_ok(t, xa, active)
            return ResetResult(np.array(xa, float), np.zeros(0), ok, reason)
        return edge

    # -- recording -----------------------------------------------------------------------
    def embed(self, xa):
        """The 12-state of a phase state, keeping its law state for :meth:`signals`.

        A law with internal states (super-twisting) integrates them in the phase state,
        but trajectories are stored in the 12-state layout.  The torques and CoP at a
        recorded sample need the law state of that very sample: the driver applies this
        to every recorded phase state, and :meth:`signals` looks the law state up by the
        exact bytes of the 12-state.  Samples it has not seen get NaN, never a guess.
        """
        xa = np.asarray(xa, float)
        x = xa[..., :12]
        if xa.ndim == 1:
            if len(self._law_states) >= _LAW_STATE_CACHE:
                self._law_states.clear()
            self._law_states[x.tobytes()] = xa[12:].copy()
        else:
            for row_full, row in zip(xa, x):
                self._law_states[row.tobytes()] = row_full[12:].copy()
        return x

    def restrict(self, x):
        """A 12-state extended with zero law states."""
        return np.concatenate([x, np.zeros(self.nw)])

    def phase_name(self, k):
        """The name of the phase of force window ``k``."""
        return "single_support" if len(self.windows) == 1 else f"single_support#{k}"

    def phase_at(self, t0):
        """The name of the phase that holds time ``t0`` (s)."""
        return self.phase_name(next(w.index for w in self.windows if w.t_lo <= t0 < w.t_hi))

    def signals(self, t, x, phase_index):
        """Torques, ground reaction, CoP, contact validity and power at recorded samples."""
        biped, nw = self.biped, self.nw
        active = list(self.active.values())  # phase order: the windows'
        n = len(t)
        tau = np.full((n, 6), np.nan)
        R = np.full((n, 2), np.nan)
        for k in range(n):
            xa = x[k]
            if nw:
                w = self._law_states.get(np.ascontiguousarray(xa, float).tobytes())
                if w is None:
                    continue
                xa = np.concatenate([xa, w])
            tau[k], R[k] = self.contact(t[k], xa, active[phase_index[k]])
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = tau[:, 0] / R[:, 1]
        margins = np.array([biped.contact_margins(a, r) for a, r in zip(tau[:, 0], R)]).reshape(n, 5)
        out = {"torques": tau, "grf": R, "cop": cop, "contact_ok": np.all(margins >= 0, axis=1),
               "power": biped.joint_power(x, tau), "external_power": np.zeros(n)}
        for k in range(n) if self.disturbances else ():  # the pushes' power where one is active
            out["external_power"][k] = biped.external_power(x[k], active[phase_index[k]])
        if self.controller is not None and hasattr(self.controller, "output_signals"):
            out.update(self.controller.output_signals(x))
        return out

    # -- the hybrid system -----------------------------------------------------------------
    def hybrid_system(self) -> HybridSystem:
        """One phase per force window, each ending in heel strike (a step) or, before the
        last window, in the identity at the window's edge (not a step)."""
        step_guards = self.step_guards()
        embed = self.embed if self.nw else None
        restrict = self.restrict if self.nw else None
        phases, transitions = {}, []
        for win in self.windows:
            name = self.phase_name(win.index)
            guards = step_guards + self.contact_guards(win.active)
            wg = window_guard(win)
            if wg is not None:
                guards.append(wg)
            phases[name] = Phase(name, self.names, self.rhs(win.active), tuple(guards), embed, restrict,
                                 self.jacobian(win.active))
            transitions.append(Transition(name, "heel_strike", name, self.heel_strike(win.active),
                                          ends_step=True))
            if wg is not None:
                nxt = self.windows[win.index + 1]
                transitions.append(Transition(name, "force_window", self.phase_name(nxt.index),
                                              self.window_edge(nxt.active)))
        return HybridSystem(self.names[:12], phases, tuple(transitions), self.phase_at(0.0),
                            self.biped.section(), self.signals,
                            self.phase_at if len(self.windows) > 1 else None,
                            start_check=self.start_check if self.biped.check_contact else None)
