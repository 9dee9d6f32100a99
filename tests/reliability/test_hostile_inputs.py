"""Hostile and edge inputs: each is a ValueError naming the culprit, or a failure status
with the reason, never a crash, a hang or a wrong "success".

tests/hybrid/test_simulate.py covers the compass gait's bad states and options; this file
covers every model, the analysis entry points, and the walker states that make no sense.
"""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import continue_cycles, sweep

NAN, INF = float("nan"), float("inf")

# (model class, a parameter, the unit-ful check's wording for a negative value)
MODELS = [
    (hg.CompassGait, "m", "> 0"),
    (hg.CompassGait, "mH", "> 0"),
    (hg.AsymmetricCompassGait, "m2", "> 0"),
    (hg.AsymmetricCompassGait, "a1", "> 0"),
    (hg.RimlessWheel, "m", "> 0"),
    (hg.RimlessWheel, "I", ">= 0"),
    (hg.KneedWalker, "mu", ">= 0"),
    (hg.Biped7, "m3", "> 0"),
    (hg.Biped7, "l4", "> 0"),
]


@pytest.mark.parametrize("cls, name, _", MODELS)
@pytest.mark.parametrize("value, match", [(NAN, "finite"), (INF, "finite"), (-INF, "finite"),
                                          ("1.0", "real number"), (True, "real number"),
                                          (None, "real number")])
def test_non_numeric_and_non_finite_parameters_raise_naming_them(cls, name, _, value, match):
    with pytest.raises(ValueError, match=f"{name} must be .*{match}|{name} must be a {match}"):
        cls(**{name: value})


@pytest.mark.parametrize("cls, name, bound", MODELS)
def test_negative_masses_and_lengths_raise_with_the_allowed_range(cls, name, bound):
    with pytest.raises(ValueError, match=f"{name} must be {bound}"):
        cls(**{name: -1.0})


def test_negative_physical_masses_of_the_kneed_walker_raise():
    kw = dict(mc=10, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35, b3=0.25)
    for name in ("mc", "m2", "m3", "b2", "a3"):
        with pytest.raises(ValueError, match=name):
            hg.KneedWalker.from_physical(**{**kw, name: -0.1})


@pytest.mark.parametrize("cls", [hg.CompassGait, hg.AsymmetricCompassGait, hg.SimplestWalker,
                                 hg.RimlessWheel, hg.KneedWalker])
@pytest.mark.parametrize("gamma", [math.pi / 2, -2.0, 10.0, NAN])
def test_out_of_range_slopes_raise(cls, gamma):
    with pytest.raises(ValueError, match="gamma"):
        cls(gamma=gamma)


def test_with_params_rejects_unknown_and_invalid_changes():
    with pytest.raises(ValueError, match="unknown parameter"):
        hg.CompassGait().with_params(slope=0.1)
    with pytest.raises(ValueError, match="gamma"):
        hg.SimplestWalker().with_params(gamma=2.0)
    with pytest.raises(ValueError, match="k must be > 0"):
        hg.CompassGait().scaled(-2.0)


def _models():
    return [hg.CompassGait(), hg.AsymmetricCompassGait(m2=5.2), hg.SimplestWalker(), hg.RimlessWheel(),
            hg.KneedWalker(), hg.Biped7()]


@pytest.mark.parametrize("model", _models(), ids=lambda m: type(m).__name__)
def test_wrong_shapes_and_non_finite_states_raise_everywhere(model):
    n = len(model.state_names)
    good = model.default_guess()
    bad = {"shape": [np.zeros(n + 1), np.zeros((n, 1)), np.zeros(0), good[:-1]],
           "finite": [np.r_[good[:-1], NAN], np.r_[INF, good[1:]]]}
    for match, states in bad.items():
        for x in states:
            with pytest.raises(ValueError, match=match):
                hg.simulate(model, x)
            with pytest.raises(ValueError, match=match):
                hg.step_map(model, x)
            with pytest.raises(ValueError, match=match):
                hg.find_limit_cycle(model, x)


@pytest.mark.parametrize("x0, match", [
    ([1.7, -1.7, -1.7, 0, 0, 0], "th1"),  # hip below the slope
    ([0.2, -0.2, -0.1, -1.0, 0, 0], "past its stop"),  # hyperextended knee
    ([-0.3, 0.1, 0.1, -1.0, 0, 0], "below the ground"),  # swing foot in the ground ahead
])
def test_kneed_walker_rejects_states_below_the_ground_or_past_the_knee_stop(x0, match):
    with pytest.raises(ValueError, match=match):
        hg.simulate(hg.KneedWalker(), x0)


def test_a_kneed_start_on_the_section_is_accepted():
    w = hg.KneedWalker()
    x = w.hybrid.section.lift(np.array([0.27, -0.27, -0.11]))
    w.validate_state(x)  # foot on the ground behind, knee straight
    w.validate_state(np.r_[x[:2], x[2] - 0.3, x[3:]])  # flexed knee


@pytest.mark.parametrize("tol", [1e-8, {"rtol": 1e-8}, "tight"])
def test_tolerances_of_the_wrong_type_raise(compass, compass_cycle, tol):
    with pytest.raises(ValueError, match="tol must be a Tolerances"):
        hg.simulate(compass, compass_cycle.state, tol=tol)


def test_guard_samples_are_rejected_by_the_fast_backend(compass, compass_cycle):
    pytest.importorskip("numba")
    with pytest.raises(ValueError, match="guard_samples"):
        hg.simulate(compass, compass_cycle.state, backend="fast", tol=hg.Tolerances(guard_samples=2))


# -- guesses that fall, parameters with no gait, Newton that diverges ------------------------------
@pytest.mark.parametrize("guess", [[0.271, -0.271, -1.5, -0.9], [0.3, -0.3, -0.1, 0.0]])
def test_a_guess_that_falls_at_once_is_a_failed_search_with_the_reason(compass, guess):
    c = hg.find_limit_cycle(compass, guess)
    assert not c.success and not c.stable and c.iterations == 0
    assert c.message.startswith("the guess does not complete 1 step(s): fell")
    assert np.all(np.isnan(c.state)) and np.all(np.isnan(c.multipliers))
    assert "success=False" in repr(c)


@pytest.mark.parametrize("model, reason", [
    (hg.CompassGait(gamma=0.3), "fell forward"),  # far too steep: the walker runs away
    (hg.KneedWalker(gamma=0.2), "swing foot hits the ground"),
])
def test_parameters_with_no_gait_fail_with_the_reason(model, reason):
    c = hg.find_limit_cycle(model)
    assert not c.success and reason in c.message


def test_rimless_wheel_too_shallow_to_roll_has_no_fixed_point():
    """Below the slope at which the wheel can pass over the top there is no rolling gait:
    the closed form says so (NaN) and Newton's line search gives up with the residual."""
    w = hg.RimlessWheel(gamma=0.001)
    assert math.isnan(w.fixed_point_rate())
    c = hg.find_limit_cycle(w)
    assert not c.success and "line search failed" in c.message


def test_newton_out_of_iterations_reports_the_residual(compass):
    c = hg.find_limit_cycle(compass, [0.271, -0.271, -1.0, -0.4], max_iter=1)
    assert not c.success and c.iterations == 1
    assert c.message.startswith("Newton did not converge in 1 iterations (residual ")
    residual = float(c.message.split("residual ")[1].rstrip(")"))
    assert residual > hg.Tolerances().newton


def test_a_failed_search_is_never_marked_stable_or_converged(compass):
    for guess in ([0.5, -0.5, -2.5, -1.0], [0.1, -0.1, -0.6, -0.2]):
        c = hg.find_limit_cycle(compass, guess)
        assert not c.success and not c.stable and math.isnan(c.residual)


# -- the analysis entry points ----------------------------------------------------------------------
def test_sweep_rejects_non_finite_or_empty_grids(compass):
    for values in ([0.05, NAN], [INF], []):
        with pytest.raises(ValueError, match="non-empty sequence of finite numbers"):
            sweep(compass, {"gamma": values}, progress=False)
    with pytest.raises(ValueError, match="executor"):
        sweep(compass, {"gamma": [0.05]}, executor="threads", progress=False)


def test_continuation_rejects_bad_steps(simplest, simplest_cycle):
    with pytest.raises(ValueError, match="step must be > 0"):
        continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.01, step=-1e-3)
    failed = hg.find_limit_cycle(simplest, [0.3, -0.3, -0.01, 0.0])
    assert not failed.success
    with pytest.raises(ValueError, match="converged LimitCycle"):
        continue_cycles(simplest, "gamma", start=failed, stop=0.01)


# -- user slips found by a walkthrough of the docs (each was a late or cryptic error) --
def test_typos_in_backend_or_method_raise_before_computing(compass, compass_cycle):
    with pytest.raises(ValueError, match="backend must be 'scipy' or 'fast', got 'numba'"):
        hg.find_limit_cycle(compass, backend="numba")
    with pytest.raises(ValueError, match="method must be one of"):
        hg.find_limit_cycle(compass, method="Euler")
    with pytest.raises(ValueError, match="backend must be"):
        sweep(compass, {"m": [5.0]}, backend="fsat", progress=False)
    with pytest.raises(ValueError, match="integrator must be one of"):
        continue_cycles(compass, "m", start=compass_cycle, stop=6.0, integrator="Euler")
    with pytest.raises(ValueError, match="max_iter must be an integer >= 1"):
        hg.find_limit_cycle(compass, max_iter=-3)


def test_a_model_class_instead_of_an_instance_is_named(compass_cycle):
    for call in (lambda: hg.simulate(hg.CompassGait, compass_cycle.state),
                 lambda: hg.find_limit_cycle(hg.CompassGait),
                 lambda: hg.step_map(hg.CompassGait, compass_cycle.state)):
        with pytest.raises(ValueError, match=r"walker instance, e.g. CompassGait\(\)"):
            call()
    with pytest.raises(ValueError, match="must be an array of 4 numbers"):
        hg.simulate(hg.CompassGait(), "x")


def test_continuation_checks_its_inputs_against_each_other(compass, compass_cycle):
    with pytest.raises(ValueError, match="start is a cycle of CompassGait"):
        continue_cycles(hg.SimplestWalker(), "gamma", start=compass_cycle, stop=0.012)
    with pytest.raises(ValueError, match="not of the model continued"):
        continue_cycles(compass.with_params(gamma=0.07), "gamma", start=compass_cycle, stop=0.08)
    with pytest.raises(ValueError, match="stop must be a finite"):
        continue_cycles(compass, "m", start=compass_cycle, stop=float("nan"))
    with pytest.raises(ValueError, match="stop = -1.0 is not a valid value of m: m must be > 0 kg"):
        continue_cycles(compass, "m", start=compass_cycle, stop=-1.0)
    with pytest.raises(ValueError, match="max_points must be an integer >= 2"):
        continue_cycles(compass, "m", start=compass_cycle, stop=6.0, max_points=0)
    with pytest.raises(ValueError, match="min_step <= step <= max_step"):
        continue_cycles(compass, "m", start=compass_cycle, stop=6.0, min_step=0.1, max_step=0.01)


def test_a_branch_that_leaves_the_valid_range_ends_with_a_status(compass, compass_cycle):
    # Toward m = 1e-4 kg with large steps: the predictor overshoots m = 0 and the
    # branch ends at the edge of the range, keeping its points, instead of raising.
    b = continue_cycles(compass, "m", start=compass_cycle, stop=1e-4, step=1.0)
    assert b.status == "parameter_limit" and "m must be > 0 kg" in b.message
    assert len(b.values) >= 3 and np.all(b.values > 0)
    assert all(c.success for c in b.cycles)


def test_tied_parameters_are_refused_with_the_setter_hint():
    k = hg.KneedWalker()
    cycle = hg.find_limit_cycle(k)
    with pytest.raises(ValueError, match="mu1 cannot be changed on its own.*KneedPhysical"):
        continue_cycles(k, "mu1", start=cycle, stop=0.8)
    with pytest.raises(ValueError, match="beta1 cannot be changed on its own"):
        sweep(k, {"beta1": [0.3, 0.4]}, progress=False)


def test_a_bare_number_for_tol_and_a_non_finite_start_time_are_refused():
    """``tol`` must be a Tolerances everywhere (a bare number failed deep inside with an
    AttributeError); a NaN start time hung the driver and an infinite one reported
    'no impact': both are refused."""
    from hybridgait.analysis import step_jacobian
    from hybridgait.analysis.markov import markov_mfpt
    from hybridgait.analysis.terrain import DiscreteSlopes

    m = hg.CompassGait()
    c = hg.find_limit_cycle(m)
    for call in (lambda: hg.find_limit_cycle(m, tol=1e-8), lambda: step_jacobian(m, c.state, tol=1e-6),
                 lambda: markov_mfpt(m, c, terrain=DiscreteSlopes.gaussian(0.01, 3), tol=1e-8), lambda: hg.step_map(m, c.state, tol=1e-8)):
        with pytest.raises(ValueError, match="Tolerances"):
            call()
    for t0 in (math.nan, math.inf, "a", None):
        for call in (lambda: hg.simulate(m, c.state, t0=t0), lambda: hg.step_map(m, c.state, t0=t0),
                     lambda: step_jacobian(m, c.state, t0=t0)):
            with pytest.raises(ValueError, match="t0"):
                call()


def test_markov_chain_mesh_options_are_checked():
    """A negative or non-numeric span_factor gave a wrong MFPT or a numpy error; a float
    mesh size a TypeError."""
    from hybridgait.analysis.markov import markov_mfpt
    from hybridgait.analysis.terrain import DiscreteSlopes

    rw = hg.RimlessWheel()
    c = hg.find_limit_cycle(rw)
    t = DiscreteSlopes.gaussian(0.02, 3)
    for kw, match in ((dict(span_factor=-1.0), "span_factor"), (dict(span_factor="x"), "span_factor"),
                      (dict(span_factor=math.nan), "span_factor"), (dict(mesh=5.0), "mesh"),
                      (dict(mesh=True), "mesh")):
        with pytest.raises(ValueError, match=match):
            markov_mfpt(rw, c, terrain=t, workers=1, **{"mesh": 5, **kw})


@pytest.mark.parametrize("model", [hg.CompassGait(gamma=0.0), hg.SimplestWalker(gamma=0.0),
                                   hg.RimlessWheel(gamma=0.0), hg.KneedWalker(gamma=0.0),
                                   hg.AsymmetricCompassGait(gamma=-0.01)])
def test_no_passive_gait_on_level_or_uphill_ground(model):
    """Impacts dissipate energy that only a downhill slope restores: at gamma <= 0 there
    is no gait.  Newton used to converge there (the compass gait at 0: a 0.5 mm shuffle
    whose residual fell below the absolute Newton tolerance, 'stable')."""
    c = hg.find_limit_cycle(model)
    assert not c.success and "no passive gait" in c.message


def test_continuation_towards_level_ground_ends_before_it():
    w = hg.SimplestWalker(gamma=0.002)
    b = continue_cycles(w, "gamma", start=hg.find_limit_cycle(w), stop=-0.001, step=0.0005)
    assert b.status == "parameter_limit" and "no passive gait" in b.message
    assert np.all(b.values > 0) and b.values[-1] < 1e-5
    assert all(c.success for c in b.cycles)


def test_continuation_location_tolerance_and_stop_are_checked(simplest, simplest_cycle):
    """locate_tol <= 0 made Brent refuse and the period doubling vanish silently; a
    string stop was converted."""
    from hybridgait.analysis import switch_branch

    for kw, match in ((dict(stop=0.0152, locate_tol=0), "locate_tol"),
                      (dict(stop=0.0152, locate_tol=math.nan), "locate_tol"),
                      (dict(stop="0.01"), "stop"), (dict(stop=True), "stop")):
        with pytest.raises(ValueError, match=match):
            continue_cycles(simplest, "gamma", start=simplest_cycle, **kw)
    with pytest.raises(ValueError, match="Bifurcation"):
        switch_branch(simplest, "gamma", None, stop=0.016)


@pytest.mark.parametrize("step", [0, -1e-6, math.nan, 2.0, "x"])
def test_gait_sensitivity_difference_step_is_checked(step):
    """step=0 divided by zero and returned NaN matrices (their repr then raised)."""
    from hybridgait.analysis.terrain import gait_sensitivity

    m = hg.CompassGait()
    with pytest.raises(ValueError, match="step"):
        gait_sensitivity(m, hg.find_limit_cycle(m), step=step)


def test_simulation_options_and_callables_are_checked():
    """These reached scipy, the driver or Python's call machinery with their own errors."""
    m = hg.CompassGait()
    c = hg.find_limit_cycle(m)
    for kw, match in ((dict(max_step=0), "max_step"), (dict(max_step=-1.0), "max_step"),
                      (dict(max_step=math.nan), "max_step"), (dict(record="no"), "record"),
                      (dict(disturbances=5), "disturbances")):
        with pytest.raises(ValueError, match=match):
            hg.simulate(m, c.state, **kw)
    with pytest.raises(ValueError, match="setter"):
        continue_cycles(m, "gamma", start=c, stop=0.06, setter=5)
    robot = hg.Biped7()
    with pytest.raises(ValueError, match="controller"):
        hg.simulate(robot, robot.default_guess(), controller="twist")
