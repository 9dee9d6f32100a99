"""``step_map(..., backend="fast")`` checks its state like the reference path.

The fast path runs ``check_state``'s checks inline (and ``check_state`` itself only
when one fails, for its message); the errors must be the reference's.
"""
import numpy as np
import pytest

import hybridgait as hg

pytest.importorskip("numba")


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([0.2, -0.2, np.nan, 0.0]),
                                 np.array([0.2, -0.2, np.inf, 0.0]), [2.0, -2.0, -0.5, 0.1]])
def test_invalid_states_raise_the_reference_errors(bad):
    model = hg.CompassGait()
    with pytest.raises(ValueError) as ref:
        hg.step_map(model, bad)
    with pytest.raises(ValueError) as got:
        hg.step_map(model, bad, backend="fast")
    assert str(got.value) == str(ref.value)


def test_list_and_strided_states_give_the_array_result():
    model = hg.CompassGait()
    x = hg.find_limit_cycle(model).state
    a = hg.step_map(model, x, backend="fast")
    b = hg.step_map(model, list(x), backend="fast")
    X = np.zeros((4, 2))
    X[:, 0] = x
    c = hg.step_map(model, X[:, 0], backend="fast")  # not contiguous
    for r in (b, c):
        assert r.success and np.array_equal(r.state, a.state) and r.step_time == a.step_time
        assert r.nfev == a.nfev and r.message == a.message


def test_tolerances_are_not_mixed_up_between_calls():
    model = hg.CompassGait()
    x = hg.find_limit_cycle(model).state
    loose, tight = hg.Tolerances(rtol=1e-6, atol=1e-6), hg.Tolerances(rtol=1e-11, atol=1e-11)
    for tol in (loose, tight, loose):
        ref = hg.step_map(model, x, tol=tol)
        got = hg.step_map(model, x, tol=tol, backend="fast")
        assert got.nfev == ref.nfev
        got0 = hg.step_map(model, x, tol=tol, backend="fast", t0=1.5)
        assert got0.impacts[-1].t == pytest.approx(got.impacts[-1].t + 1.5)


def test_fast_result_objects_are_ordinary_frozen_dataclasses():
    """``step_map_fast`` builds its ``StepResult`` and ``Impact`` objects without their
    ``__init__``: they must be indistinguishable from ``__init__``-built ones."""
    import dataclasses
    import pickle

    from hybridgait.analysis.step_map import StepResult
    from hybridgait.hybrid.trajectory import Impact

    model = hg.CompassGait()
    r = hg.step_map(model, model.default_guess(), backend="fast")
    again = StepResult(**{f.name: getattr(r, f.name) for f in dataclasses.fields(r)})
    assert repr(again) == repr(r)
    for imp in r.impacts:
        built = Impact(**{f.name: getattr(imp, f.name) for f in dataclasses.fields(imp)})
        assert repr(built) == repr(imp)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = "fell"
    assert dataclasses.replace(r, nfev=0).nfev == 0
    back = pickle.loads(pickle.dumps(r))
    assert repr(back) == repr(r) and np.array_equal(back.state, r.state)


def _models_with_compiled_checks():
    from hybridgait.models import KneedWalker

    return [hg.CompassGait(), hg.SimplestWalker(), KneedWalker(), KneedWalker(stance_leg="lumped")]


def _random_states(model, n, rng):
    """Start states around the boundaries of ``validate_state``: stance angles up to
    past pi/2, knees on both sides of their stop (within ulps of it too), swing feet
    above and below the ground, in front and behind."""
    nq = len(model.state_names) // 2
    X = rng.uniform(-1.0, 1.0, (n, 2 * nq)) * np.r_[np.full(nq, 1.7), np.full(nq, 2.0)]
    if nq == 3:
        near = rng.random(n) < 0.3
        X[near, 2] = X[near, 1] + rng.choice([-2e-9, 1e-9, 0.0, 2e-9, 1e-9 + 1e-17], near.sum())
    return X


@pytest.mark.parametrize("model", _models_with_compiled_checks(), ids=lambda m: type(m).__name__)
def test_compiled_start_check_is_validate_state(model):
    """The kernels' ``start_ok`` (the model's ``validate_state`` compiled, run before a
    fast step map) accepts exactly the states the model accepts."""
    from hybridgait.fast import _api

    b = _api.bind(model)
    assert b.check == 1
    rng = np.random.default_rng(7)
    n_bad = 0
    for x in _random_states(model, 3000, rng):
        try:
            model.validate_state(x)
            ok = True
        except ValueError:
            ok = False
            n_bad += 1
        assert bool(b.mod.start_ok(x, b.p)) == ok, x
    assert 300 < n_bad < 2700  # both sides of the boundary were exercised


@pytest.mark.parametrize("model", _models_with_compiled_checks(), ids=lambda m: type(m).__name__)
def test_invalid_start_states_raise_the_models_error(model):
    rng = np.random.default_rng(3)
    for x in _random_states(model, 400, rng):
        try:
            model.validate_state(x)
        except ValueError as exc:
            with pytest.raises(ValueError) as got:
                hg.step_map(model, x, backend="fast")
            assert str(got.value) == str(exc)


@pytest.mark.parametrize("model", _models_with_compiled_checks(), ids=lambda m: type(m).__name__)
def test_compiled_step_length_is_the_models(model):
    x = model.default_guess()
    for _ in range(3):
        r = hg.step_map(model, x, backend="fast")
        assert r.success
        heel = [i for i in r.impacts if i.ends_step][-1]
        assert r.step_length == model.step_length(heel.state_minus)  # the same operations
        x = r.state


def test_a_start_check_disagreement_falls_back_to_the_model(monkeypatch):
    """Where the compiled check rejects a state the model's own check accepts (which the
    test above rules out, but a boundary case in the last bit could), the map runs
    unchecked instead of failing."""
    import dataclasses

    from hybridgait.fast import _api
    from hybridgait.hybrid.tolerances import DEFAULT_TOLERANCES

    model = hg.CompassGait()
    b = _api.bind(model)
    lenient = dataclasses.replace(b, validate=lambda x, name="x0": None)
    monkeypatch.setitem(_api._BY_ID, (id(model), id(None)), (model, None, lenient))
    x = np.array([1.65, -0.2, -0.5, 0.1])  # th_st past pi/2: start_ok rejects it
    assert not b.mod.start_ok(x, b.p)
    r = hg.step_map(model, x, backend="fast")
    # The map ran (a rejected start would come back with no evaluations), unchecked:
    # the header of the compiled map without the check.
    out = np.empty(b.out_size)
    b.mod.run_packed(b.ptab, b.gtab, x, b.p, b.ph0, 1, _api._tolv_cached(b, DEFAULT_TOLERANCES, 0.0),
                     0, out)
    assert r.nfev > 0 and r.nfev == int(out[5])
    assert r.status == _api._STATUS[int(out[0])]
