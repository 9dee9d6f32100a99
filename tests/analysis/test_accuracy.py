"""``step_map_error``: the map at a tolerance against a tighter one."""
import math

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import step_map_error


@pytest.fixture(scope="module")
def walker():
    cg = hg.CompassGait()
    return cg, hg.find_limit_cycle(cg).state


def _tol(r):
    return hg.Tolerances(rtol=r, atol=r / 10)


def test_the_estimate_is_the_error_of_the_coarse_map(walker):
    """DOP853's map error on the compass gait is proportional to rtol, so the difference
    with a 100 times tighter map is the coarse map's error to about 1 %: against the
    error measured with a 10^6 times tighter map, within 10 %."""
    cg, x = walker
    e = step_map_error(cg, x, tol=_tol(1e-7))
    assert e.success and e.rtol == 1e-7 and e.tight_rtol == pytest.approx(1e-9)
    true = step_map_error(cg, x, tol=_tol(1e-7), factor=1e6)
    assert true.tight_rtol == pytest.approx(1e-13)
    assert e.state_error == pytest.approx(true.state_error, rel=0.1)
    assert e.step_time_error == pytest.approx(true.step_time_error, rel=0.1)
    assert 1e-9 < e.relative_state_error < 1e-6
    # Tighter tolerance, smaller error: two decades of rtol, about two decades of error.
    finer = step_map_error(cg, x, tol=_tol(1e-9))
    assert 30 < e.state_error / finer.state_error < 300


def test_the_tight_rtol_stays_at_scipys_floor(walker):
    cg, x = walker
    e = step_map_error(cg, x, tol=_tol(1e-12), factor=1e6)
    assert e.success and e.tight_rtol == 100 * np.finfo(float).eps
    assert e.tight.state.shape == x.shape


def test_a_failed_map_is_a_result_not_an_error(walker):
    cg, _ = walker
    e = step_map_error(cg, np.array([0.3, -0.3, 3.0, 0.0]))
    assert not e.success and "fell" in e.message and math.isnan(e.state_error)
    assert e.message.count("fell") == 1  # the same reason at both tolerances, said once


@pytest.mark.parametrize("factor", [1.0, 0.5, -3, float("inf"), True, "10"])
def test_bad_factors_raise(walker, factor):
    cg, x = walker
    with pytest.raises(ValueError, match="factor must be a finite number > 1"):
        step_map_error(cg, x, factor=factor)


def test_bad_tolerances_raise(walker):
    cg, x = walker
    with pytest.raises(ValueError, match="tol must be a Tolerances"):
        step_map_error(cg, x, tol=1e-8)
    # No tighter reference below scipy's rtol floor: refused, not compared with a looser one.
    with pytest.raises(ValueError, match="tol.rtol must be >"):
        step_map_error(cg, x, tol=hg.Tolerances(rtol=1.5e-14, atol=1.5e-15))


def test_numpy_factors_are_numbers(walker):
    cg, x = walker
    a = step_map_error(cg, x, tol=_tol(1e-8), factor=np.int64(10))
    b = step_map_error(cg, x, tol=_tol(1e-8), factor=10.0)
    assert a.state_error == b.state_error


def test_fast_backend_gives_the_same_estimate(walker):
    pytest.importorskip("numba")
    cg, x = walker
    ref = step_map_error(cg, x, tol=_tol(1e-8))
    fast = step_map_error(cg, x, tol=_tol(1e-8), backend="fast")
    assert fast.state_error == pytest.approx(ref.state_error, rel=1e-3)
