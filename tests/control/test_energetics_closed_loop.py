"""Energy budget of the closed-loop 7-link biped (hybridgait.analysis.energetics).

The joint torques' power ``tau . (A' dq)`` and the push's ``F . v`` are integrated on
the recorded samples; the balance ``dT = W_gravity + W_joints + W_push - loss`` then
closes to the quadrature error.  Independent checks: on a period-one gait on level
ground the torques put back exactly what the impact takes; a constant horizontal push
does ``F_x`` times the displacement of its point over the window.
"""
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import energy_budget
from hybridgait.hybrid.forces import ExternalForce

#: The closed-loop walks of conftest.py (its WALK_TOL).
WALK_TOL = hg.Tolerances(rtol=1e-8, atol=1e-10)


def test_budget_of_the_nominal_walk_closes(biped, nominal_walk):
    ctrl, traj = nominal_walk
    b = energy_budget(traj)
    assert b.footfalls == 3 and b.status == "completed"
    assert b.relative_residual < 1e-6
    assert b.actuator_positive_work > 0 > b.actuator_negative_work
    assert b.actuator_work == pytest.approx(b.actuator_positive_work + b.actuator_negative_work, rel=1e-12)
    # Level ground: gravity's work is the drop of the centre of mass from start to end.
    V0, V1 = biped.energy_terms(traj.x[0])[1], biped.energy_terms(traj.x[-1])[1]
    assert b.gravity_work == pytest.approx(V0 - V1, rel=1e-12, abs=1e-12)
    assert b.distance == pytest.approx(3 * ctrl.outputs.step_length, rel=1e-6)
    assert 0 < b.cost_of_transport < 1
    # The power signal is the torques' power on the relative joint rates.
    k = len(traj.t) // 2
    dq = traj.x[k, 6:12]
    rel = np.r_[dq[0], np.diff(dq)]
    assert traj.signals["power"][k] == pytest.approx(traj.signals["torques"][k] @ rel, rel=1e-12)


def test_on_a_gait_the_torques_pay_for_the_impact(biped):
    pytest.importorskip("numba")
    from hybridgait.control import TwistingWalkingController

    ctrl = TwistingWalkingController(biped)
    cycle = hg.find_limit_cycle(biped, controller=ctrl, backend="fast")
    assert cycle.success, cycle.message
    b = energy_budget(cycle, controller=ctrl, backend="fast")
    assert b.footfalls == 1 and b.impacts == 1
    assert abs(b.gravity_work) < 1e-6 * b.impact_loss
    assert b.actuator_work == pytest.approx(b.impact_loss, rel=1e-4)
    assert b.cost_of_transport == pytest.approx(b.actuator_positive_work / (b.weight * ctrl.outputs.step_length),
                                                rel=1e-6)
    # Without its controller the plant cannot walk the cycle: the error says so.
    with pytest.raises(ValueError, match="needs its controller="):
        energy_budget(cycle)


def test_push_work_is_force_times_displacement(biped, nominal_walk):
    """With samples at most 5 ms apart (``max_step``): the solver's own steps leave
    11 samples in the window and a quadrature error of 3e-5 of the push's work."""
    ctrl, _ = nominal_walk
    push = ExternalForce("torso_com", (30.0, 0.0), t_start=0.1, duration=0.1)
    traj = hg.simulate(biped, ctrl.start_state(), steps=1, controller=ctrl, tol=WALK_TOL, disturbances=[push],
                       max_step=0.005)
    assert traj.success, traj.message
    b = energy_budget(traj)
    edges = [i for i in traj.impacts if i.kind == "force_window"]
    assert len(edges) == 2
    # The window's edges are transitions of the trajectory, not impacts of the budget.
    assert b.impacts == 1 and b.impact_kinds == ("heel_strike",)
    x0, x1 = (biped.point("torso_com", i.state_minus[:6])[0] for i in edges)
    assert b.external_work == pytest.approx(30.0 * (x1 - x0), rel=1e-6)
    assert b.external_work > 0
    assert b.relative_residual < 1e-6


def test_step_budgets_of_the_closed_loop_add_up(nominal_walk):
    from hybridgait.analysis import step_budgets

    _, traj = nominal_walk
    whole, steps = energy_budget(traj), step_budgets(traj)
    assert len(steps) == 3
    for k in ("impact_loss", "actuator_work", "actuator_positive_work", "gravity_work", "kinetic_change"):
        assert sum(getattr(b, k) for b in steps) == pytest.approx(getattr(whole, k), rel=1e-10, abs=1e-12)
    assert all(b.relative_residual < 1e-6 for b in steps)


def test_closed_loop_budget_needs_the_samples(biped, nominal_walk):
    ctrl, _ = nominal_walk
    traj = hg.simulate(biped, ctrl.start_state(), steps=1, controller=ctrl, tol=WALK_TOL, record=False)
    with pytest.raises(ValueError, match="record=True"):
        energy_budget(traj)
