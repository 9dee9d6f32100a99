"""Exact step-map Jacobians (variational equations + saltation) against finite differences."""
import dataclasses

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import fd_jacobian, section_map, section_map_jacobian, step_jacobian
from hybridgait.hybrid import HybridSystem, Phase, Transition, ResetResult, Guard
from hybridgait.models import _legs

FINE = hg.Tolerances(rtol=1e-13, atol=1e-14)


def _central(model, z, h, tol=FINE):
    cols = []
    for j in range(z.size):
        e = np.zeros(z.size)
        e[j] = h
        cols.append((section_map(model, z + e, tol=tol)[0] - section_map(model, z - e, tol=tol)[0]) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("name", ["simplest", "compass"])
def test_section_jacobian_matches_central_differences(name, request):
    model = request.getfixturevalue(name)
    cycle = request.getfixturevalue(f"{name}_cycle")
    z = model.hybrid.section.reduce(cycle.state)
    _, J, _ = section_map_jacobian(model, z, tol=FINE)
    # Central differences converge to J as h^2: the error falls ~4x when h halves,
    # which shows the variational Jacobian is the limit (not just close to it).
    e1 = np.max(np.abs(_central(model, z, 2e-4) - J))
    e2 = np.max(np.abs(_central(model, z, 1e-4) - J))
    assert 3.5 < e1 / e2 < 4.5
    # Richardson extrapolation of the two removes the h^2 term.
    R = (4 * _central(model, z, 1e-4) - _central(model, z, 2e-4)) / 3
    assert np.max(np.abs(R - J)) < 1e-3 * e2 + 1e-7


def test_simplest_walker_has_an_exact_zero_multiplier(simplest_cycle):
    # The limit model's swing rate after heel strike is a function of the stance
    # rate (dth_sw+ = cos(2 th) dth_st+), so the section map has rank 2 (Garcia et al.
    # 1998); finite differences leave it at ~1e-5, the variational Jacobian at rounding.
    assert abs(simplest_cycle.multipliers[-1]) < 1e-12
    lam = simplest_cycle.multipliers[:2]
    # Garcia et al. 1998: eigenvalues -0.19 +- 0.56 i at gamma = 0.009.
    assert np.allclose(lam.real, -0.19, atol=5e-3) and np.allclose(abs(lam.imag), 0.558, atol=5e-3)


@pytest.mark.parametrize("name", ["simplest", "compass"])
def test_reset_jacobian_matches_central_difference(name, request):
    model = request.getfixturevalue(name)
    cycle = request.getfixturevalue(f"{name}_cycle")
    xm = cycle.steps[0].impacts[-1].state_minus
    tr = model.hybrid.transitions[0]
    exact = tr.reset_jacobian(0.0, xm)
    fd = fd_jacobian(lambda y: tr.reset(0.0, y).state, xm)
    # fd_jacobian's step eps^(1/3) leaves an error ~ eps^(2/3) ~ 4e-11 times the scale.
    assert np.max(np.abs(exact - fd)) < 1e-8


def test_limit_cycle_variational_and_fd_agree(compass, compass_cycle):
    fd = hg.find_limit_cycle(compass, jacobian="fd")
    assert np.allclose(fd.state, compass_cycle.state, atol=1e-8)
    assert np.max(np.abs(np.sort_complex(fd.multipliers) - np.sort_complex(compass_cycle.multipliers))) < 1e-3
    with pytest.raises(ValueError, match="jacobian"):
        hg.find_limit_cycle(compass, jacobian="exact")


def test_multipliers_converge_with_the_integration_tolerance(compass, compass_cycle):
    fine = hg.find_limit_cycle(compass, compass_cycle.state, tol=FINE)
    diff = np.max(np.abs(np.sort_complex(fine.multipliers) - np.sort_complex(compass_cycle.multipliers)))
    # Default rtol = 1e-11: multipliers agree with the rtol = 1e-13 ones to ~1e-9.
    assert diff < 1e-8


@dataclasses.dataclass(frozen=True)
class SplitCompass(hg.CompassGait):
    """The compass gait cut at mid-stance into two phases, the second in scaled
    coordinates ``y = 2 x`` (embed ``y/2``, restrict ``2x``), with no model-supplied
    Jacobians: exercises intermediate saltation, embed/restrict and the fallbacks."""

    def _build_hybrid(self):
        base = hg.CompassGait._build_hybrid(self)
        sw = base.phases["swing"]
        heel = base.transitions[0]
        mid = Guard("mid_stance", lambda t, x: x[0], direction=-1, reason="mid-stance")
        a = Phase("early", _legs.STATE, sw.rhs, guards=(mid,) + sw.guards[1:])
        sc = lambda g: dataclasses.replace(  # noqa: E731
            g, fun=lambda t, y, f=g.fun: f(t, y / 2),
            armed=None if g.armed is None else (lambda t, y, f=g.armed: f(t, y / 2)))
        b = Phase("late", tuple(f"2{n}" for n in _legs.STATE),
                  lambda t, y: 2 * np.asarray(sw.rhs(t, y / 2)), guards=tuple(sc(g) for g in sw.guards),
                  embed=lambda y: np.asarray(y) / 2, restrict=lambda x: 2 * np.asarray(x))
        t1 = Transition("early", "mid_stance", "late", lambda t, x: ResetResult(2 * np.asarray(x)))
        t2 = Transition("late", "heel_strike", "early", lambda t, y: heel.reset(t, y / 2), ends_step=True)
        return HybridSystem(_legs.STATE, {"early": a, "late": b}, (t1, t2), "early", base.section)


def test_two_phase_model_with_embed_gives_the_same_multipliers(compass, compass_cycle):
    split = SplitCompass()
    c = hg.find_limit_cycle(split, compass_cycle.state)
    assert c.success
    assert np.allclose(c.state, compass_cycle.state, atol=1e-8)
    d = np.max(np.abs(np.sort_complex(c.multipliers) - np.sort_complex(compass_cycle.multipliers)))
    assert d < 1e-7
    z = split.hybrid.section.reduce(c.state)
    _, J, _ = section_map_jacobian(split, z)
    R = (4 * _central(split, z, 1e-4) - _central(split, z, 2e-4)) / 3
    assert np.max(np.abs(R - J)) < 1e-5


def test_step_jacobian_reports_a_fall(compass):
    x = np.array([0.2, -0.2, 0.5, 0.0])  # rolling backward: falls
    r = step_jacobian(compass, x)
    assert not r.success and r.status == "fell" and np.all(np.isnan(r.jacobian))
    rr = hg.step_map(compass, x)
    assert rr.status == r.status


def test_step_time_gradient_matches_central_difference(compass, compass_cycle):
    x = compass_cycle.state
    r = step_jacobian(compass, x, tol=FINE)
    h = 1e-5
    g = [(hg.step_map(compass, x + h * e, tol=FINE).step_time - hg.step_map(compass, x - h * e, tol=FINE).step_time)
         / (2 * h) for e in np.eye(4)]
    assert np.allclose(r.time_gradient, g, atol=1e-5)
