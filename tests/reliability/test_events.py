"""Numerical edge cases of event location: two crossings in one step, grazing, Zeno-like
impacts, and a vector field that leaves its domain (docs/numerics.md, "Events: edge cases").

The toy systems have closed-form solutions, so every expected time below is exact; the
tolerances come from ``Tolerances.event`` and round-off, not from tuning.
"""
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.hybrid import (DomainError, Guard, HybridSystem, Phase, ResetResult, Section,
                               Transition)
from hybridgait.hybrid.integrate import integrate_phase
from hybridgait.models.base import Walker

TOL = hg.Tolerances()


def ballistic(t, x):
    """Height and vertical rate of a ball under unit gravity: x(t) = v0 t - t^2 / 2."""
    return np.array([x[1], -1.0])


def ceiling(h):
    return Guard("ceiling", lambda t, x: x[0] - h, direction=+1, kind="invalid", reason="hit the ceiling")


# -- two crossings inside one integration step -----------------------------------------------
# From x = 0, v = 1 the apex is 0.5 at t = 1; a ceiling at 0.48 is crossed at t = 0.8 and
# recrossed at t = 1.2.  DOP853 integrates this quadratic exactly, so its steps grow fast and
# one of them (measured: [0.517, 1.858]) holds both crossings.
H, T_UP = 0.48, 1.0 - math.sqrt(2 * 0.02)


def test_two_crossings_in_one_step_are_missed_by_the_end_point_test():
    """The documented weakness (not a feature): with the default tolerances the sign test at
    the ends of the step sees no change.  If this starts failing, the step sizes changed
    and the tests below must pick a new ceiling to stay meaningful."""
    r = integrate_phase(ballistic, 0.0, [0.0, 1.0], (ceiling(H),), 3.0, TOL)
    assert r.status == "time_limit"
    steps = np.diff(r.t)
    assert np.any((np.array(r.t[:-1]) < T_UP) & (np.array(r.t[1:]) > 2 - T_UP)), steps


@pytest.mark.parametrize("n", [1, 3, 16])
def test_guard_samples_find_both_crossings_in_one_step(n):
    r = integrate_phase(ballistic, 0.0, [0.0, 1.0], (ceiling(H),), 3.0, TOL.with_(guard_samples=n))
    assert r.status == "event" and r.guard.name == "ceiling"
    # The first crossing, not the second: subintervals are examined in time order.
    assert r.t_end == pytest.approx(T_UP, abs=10 * TOL.event)
    assert r.x_end[0] == pytest.approx(H, abs=1e-13)


def test_max_step_also_finds_them():
    """The other remedy: a step shorter than the excursion (0.4 here)."""
    r = integrate_phase(ballistic, 0.0, [0.0, 1.0], (ceiling(H),), 3.0, TOL, max_step=0.3)
    assert r.status == "event" and r.t_end == pytest.approx(T_UP, abs=10 * TOL.event)


def test_guard_samples_leave_single_crossings_bitwise_unchanged(compass, compass_cycle):
    """Sampling only adds evaluation points: a step map whose guard crosses once per step
    gives the same state to the last bit, so the option is safe to switch on."""
    a = hg.step_map(compass, compass_cycle.state)
    b = hg.step_map(compass, compass_cycle.state, tol=TOL.with_(guard_samples=4))
    np.testing.assert_array_equal(a.state, b.state)
    assert a.step_time == b.step_time


# -- grazing ---------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [0, 8])
def test_a_guard_the_trajectory_only_approaches_never_fires(n):
    """A ceiling 1e-12 above the apex is approached tangentially and never reached."""
    r = integrate_phase(ballistic, 0.0, [0.0, 1.0], (ceiling(0.5 + 1e-12),), 3.0,
                        TOL.with_(guard_samples=n), max_step=0.05)
    assert r.status == "time_limit"


@pytest.mark.parametrize("max_step, n", [(0.01, 4), (0.004, 1)])
def test_a_shallow_graze_is_found_when_the_samples_resolve_it(max_step, n):
    """A ceiling 1e-6 below the apex is crossed for 2 sqrt(2e-6) = 2.8e-3 time units: found
    once max_step / (n + 1) is shorter than that, as docs/numerics.md states."""
    d = 1e-6
    width = 2 * math.sqrt(2 * d)
    assert max_step / (n + 1) < width
    r = integrate_phase(ballistic, 0.0, [0.0, 1.0], (ceiling(0.5 - d),), 3.0,
                        TOL.with_(guard_samples=n), max_step=max_step)
    assert r.status == "event"
    assert r.t_end == pytest.approx(1.0 - width / 2, abs=1e-9)


def test_guard_samples_validated():
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="guard_samples"):
            hg.Tolerances(guard_samples=bad)
    for bad in (0, 2.0, False):
        with pytest.raises(ValueError, match="max_impacts"):
            hg.Tolerances(max_impacts=bad)


# -- Zeno-like impacts -------------------------------------------------------------------------
@dataclass(frozen=True)
class BouncingBall(Walker):
    """A ball bouncing with restitution ``e`` (< 1): the flights shrink geometrically and the
    bounces accumulate at ``t* = 2 v0 / (1 - e)`` (Zeno).  A bounce does not end a step; the
    step would end at ``t_step`` (a clock guard), which the ball never reaches.

    The bounce guard is armed unconditionally (as a walker's guard with an ``armed``
    predicate is): the default arming margin would instead stop seeing bounces lower
    than ``Tolerances.arming``."""

    e: float = 0.8
    t_step: float = 50.0
    ceiling: float = math.inf

    state_names = ("y", "v")
    max_step_time = 100.0

    def step_length(self, x_minus):
        return 0.0

    def default_guess(self):
        return np.array([0.0, 1.0])

    def _build_hybrid(self):
        guards = [Guard("bounce", lambda t, x: x[0], direction=-1, armed=lambda t, x: True),
                  Guard("clock", lambda t, x: t - self.t_step, direction=+1)]
        if math.isfinite(self.ceiling):
            guards.append(ceiling(self.ceiling))
        flight = Phase("flight", self.state_names, ballistic, tuple(guards))
        bounce = Transition("flight", "bounce", "flight",
                            lambda t, x: ResetResult(np.array([0.0, -self.e * x[1]]), np.array([0.0])))
        clock = Transition("flight", "clock", "flight", lambda t, x: ResetResult(np.array(x)), ends_step=True)
        sec = Section(("v",), lambda x: np.array([x[1]]), lambda z: np.array([0.0, z[0]]))
        return HybridSystem(self.state_names, {"flight": flight}, (bounce, clock), "flight", sec)


def test_zeno_bounces_stop_with_a_status_and_the_reason():
    ball = BouncingBall()
    tr = hg.simulate(ball, [0.0, 1.0], tol=TOL.with_(max_impacts=30))
    assert tr.status == "invalid" and not tr.success
    assert "Zeno" in tr.message and "30 impacts" in tr.message
    assert len(tr.impacts) == 30 and tr.steps == 0
    # The bounces are where the closed form puts them: t_k = 2 (1 - e^k) / (1 - e).
    e = ball.e
    t_k = np.array([2 * (1 - e ** k) / (1 - e) for k in range(1, 31)])
    np.testing.assert_allclose([i.t for i in tr.impacts], t_k, atol=1e-9)


def test_default_cap_ends_an_accumulation_that_would_never_reach_the_time_limit():
    tr = hg.simulate(BouncingBall(), [0.0, 1.0], record=False)
    assert tr.status == "invalid" and "Zeno" in tr.message
    assert len(tr.impacts) == TOL.max_impacts
    assert tr.impacts[-1].t < 2 / (1 - 0.8)  # before the accumulation point t* = 10


def test_the_step_jacobian_stops_zeno_bounces_and_undefined_resets_too():
    """step_jacobian has its own stepping loop: the same Zeno cap, the same status for
    a reset map raising DomainError (it looped to the time limit, or raised)."""
    from hybridgait.analysis import step_jacobian

    # guard_samples: with the variational equations DOP853's first step (the flow is a
    # polynomial) jumps over the whole first flight, up and down again (see above).
    tol = TOL.with_(max_impacts=30, guard_samples=4)
    r = step_jacobian(BouncingBall(), [0.0, 1.0], tol=tol)
    assert r.status == "invalid" and "Zeno" in r.message and "30 impacts" in r.message
    r = step_jacobian(UndefinedBounce(), [0.0, 1.0], tol=tol)
    assert r.status == "invalid" and "bounce undefined" in r.message
    r = step_jacobian(BouncingBall(e=0.0), [0.0, 1.0], max_step_time=1.0)
    assert r.status == "no_impact"


def test_few_impacts_per_step_are_not_zeno():
    """Bounces that do not accumulate before the step ends are ordinary impacts."""
    tr = hg.simulate(BouncingBall(e=0.8, t_step=5.0), [0.0, 1.0], steps=1)
    assert tr.success and tr.steps == 1
    assert [i.kind for i in tr.impacts][-1] == "clock"
    assert len(tr.impacts) - 1 == 3  # bounces at t = 2, 3.6, 4.88 before t = 5


def test_double_crossing_through_simulate_and_step_map():
    """The opt-in reaches the driver and the step map through Tolerances."""
    ball = BouncingBall(t_step=1.9, ceiling=H)
    assert hg.simulate(ball, [0.0, 1.0]).success  # missed by the end-point test
    tr = hg.simulate(ball, [0.0, 1.0], tol=TOL.with_(guard_samples=3))
    assert tr.status == "invalid" and "ceiling" in tr.message
    r = hg.step_map(ball, [0.0, 1.0], tol=TOL.with_(guard_samples=3))
    assert not r.success and r.status == "invalid"


# -- a vector field outside its domain -----------------------------------------------------------
def test_domain_error_in_the_vector_field_is_a_status():
    """x' = 1 / (1 - x) is undefined at x = 1 (reached at t = 1/2 from x = 0): the right-hand
    side raises DomainError there, and the phase ends as "invalid" with its message."""
    def rhs(t, x):
        if x[0] >= 1.0 - 1e-9:
            raise DomainError(f"x = {x[0]:.12g} at the pole x = 1")
        return np.array([1.0 / (1.0 - x[0])])

    r = integrate_phase(rhs, 0.0, [0.0], (), 2.0, TOL)
    assert r.status == "invalid" and "pole" in r.message
    assert 0.4 < r.t_end < 0.5  # the last accepted step, before the pole at t = 1/2
    assert r.x_end[0] < 1.0


@pytest.mark.parametrize("where", ["start", "interior", "brent"])
def test_domain_error_in_a_guard_is_a_status(where):
    """A guard undefined somewhere (it raises DomainError) ends the phase as "invalid",
    wherever the driver evaluates it: at the start, at the interior samples of a step
    (guard_samples) or inside Brent's search on the dense output.  x' = 1 from x = 0
    with the guard x - 0.7, undefined everywhere ("start") or everywhere but at the
    accepted step ends ("interior", "brent")."""
    state = {}

    def guard(t, x):
        v = float(x[0])
        if where == "start" or v not in state["ends"]:
            raise DomainError(f"guard undefined at x = {v:.6g}")
        return v - 0.7

    g = Guard("wall", guard, direction=+1)
    tol = TOL.with_(guard_samples=3) if where == "interior" else TOL

    def rhs(t, x):
        return np.array([1.0])

    # The accepted step ends of the same run without the guard (guards do not change
    # the steps).
    free = integrate_phase(rhs, 0.0, [0.0], (), 2.0, TOL, record=True)
    state["ends"] = {float(v[0]) for v in free.x}
    r = integrate_phase(rhs, 0.0, [0.0], (g,), 2.0, tol)
    assert r.status == "invalid" and "guard undefined" in r.message
    assert r.t_end <= 0.7


@dataclass(frozen=True)
class UndefinedBounce(BouncingBall):
    """The bouncing ball whose bounce (reset map) is undefined: it raises DomainError."""

    def _build_hybrid(self):
        hs = super()._build_hybrid()

        def reset(t, x):
            raise DomainError(f"bounce undefined at v = {x[1]:.3g}")

        trs = tuple(dataclasses.replace(tr, reset=reset) if tr.guard == "bounce" else tr
                    for tr in hs.transitions)
        return dataclasses.replace(hs, transitions=trs)


def test_domain_error_in_a_reset_map_is_a_status():
    """A reset map raising DomainError (a controller singular at the impact state, say)
    ends the run as "invalid" with its message, at the impact time."""
    tr = hg.simulate(UndefinedBounce(), [0.0, 1.0])
    assert tr.status == "invalid" and "bounce undefined" in tr.message
    assert tr.t[-1] == pytest.approx(2.0, abs=10 * TOL.event) and not tr.impacts
    r = hg.step_map(UndefinedBounce(), [0.0, 1.0])
    assert r.status == "invalid" and "bounce undefined" in r.message


def test_other_exceptions_from_the_vector_field_still_propagate():
    """Only DomainError is a result: a bug in a right-hand side is not hidden."""
    def rhs(t, x):
        raise ZeroDivisionError("bug")

    with pytest.raises(ZeroDivisionError):
        integrate_phase(rhs, 0.0, [0.0], (), 1.0, TOL)


def test_singular_decoupling_matrix_mid_walk_is_a_status_not_an_exception():
    """The biped's controller raises SingularDecouplingError where det J_h = 0 (a straight
    swing knee).  Started with the knee straightening fast, a solver stage lands there
    before the 'decoupling' guard can fire; simulate reports it (before the DomainError
    mechanism, the exception escaped from simulate)."""
    from hybridgait.control import SingularDecouplingError, TwistingWalkingController

    # Contact unchecked: this start's torques put the CoP off the foot, which the start
    # check would report first (the point here is the singular decoupling matrix).
    robot = hg.Biped7(check_contact=False)
    ctrl = TwistingWalkingController(robot)
    x = ctrl.start_state()
    # Swing leg angled back so the ankle stays above the ground (a start state in the
    # ground is rejected by Biped7.validate_state), knee almost straight (q4 - q5 = 0.02) ...
    x[3], x[4] = -0.2, -0.22
    x[10] = 3.0  # ... and straightening at 3 rad/s
    assert issubclass(SingularDecouplingError, DomainError) and issubclass(SingularDecouplingError, ValueError)
    tr = hg.simulate(robot, x, controller=ctrl, tol=hg.Tolerances(rtol=1e-8, atol=1e-10))
    assert tr.status == "invalid" and not tr.success
    assert "singular" in tr.message and "det J_h" in tr.message
    assert tr.t[-1] < 0.01  # the knee straightens within 0.02 / 3 s
