"""``continue_cycles`` on the 7-link biped's closed loop, in a gait parameter of the
controller (``controller=``, ``TwistingWalkingController.with_outputs``)."""
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import continue_cycles
from hybridgait.control import TwistingWalkingController

pytest.importorskip("numba")

TOL = hg.Tolerances(rtol=1e-9, atol=1e-10)


@pytest.fixture(scope="module")
def closed_loop():
    robot = hg.Biped7()
    ctrl = TwistingWalkingController(robot)
    x = ctrl.start_state()
    for _ in range(3):
        x = hg.step_map(robot, x, controller=ctrl, tol=TOL, backend="fast").state
    cycle = hg.find_limit_cycle(robot, x, controller=ctrl, tol=TOL, backend="fast")
    assert cycle.success
    return robot, ctrl, cycle


def test_branch_in_the_step_length(closed_loop):
    robot, ctrl, cycle = closed_loop
    br = continue_cycles(robot, "step_length", start=cycle, stop=0.16, step=2e-3, controller=ctrl,
                         tol=TOL, backend="fast", detect=False)
    assert br.success and br.status == "reached_stop" and br.values[-1] == 0.16
    assert len(br.values) >= 4 and np.all(np.diff(br.values) > 0)
    for value, c in zip(br.values, br.cycles):
        assert c.success and c.stable
        # The outputs have converged by touchdown: the swing ankle lands at the
        # commanded step length (eq. 16), the cycle's own step length.
        assert c.step_length == pytest.approx(value, abs=1e-6)
    # The last point is the cycle of the controller at the stop value.
    at_stop = ctrl.with_outputs(step_length=0.16)
    direct = hg.find_limit_cycle(robot, br.cycles[-1].state, controller=at_stop, tol=TOL, backend="fast")
    assert direct.success
    np.testing.assert_allclose(direct.state, br.cycles[-1].state, atol=1e-8)
    # The multipliers move continuously along the branch.
    rho = [np.abs(c.multipliers).max() for c in br.cycles]
    assert np.all(np.abs(np.diff(rho)) < 0.01)


def test_closed_loop_parameters_are_checked(closed_loop):
    robot, ctrl, cycle = closed_loop
    with pytest.raises(ValueError, match="gait parameters"):
        continue_cycles(robot, "m3", start=cycle, stop=21.0, controller=ctrl, backend="fast")
    with pytest.raises(ValueError, match="setter"):
        continue_cycles(robot, "step_length", start=cycle, stop=0.16, controller=ctrl,
                        setter=lambda m, v: m, backend="fast")
    with pytest.raises(ValueError, match="not a gait parameter"):
        ctrl.with_outputs(gains=1.0)
    with pytest.raises(ValueError, match="step_length"):
        ctrl.with_outputs(step_length=-0.1)
    c2 = ctrl.with_outputs(hip_ratio=0.65)
    assert c2.outputs.hip_ratio == 0.65 and ctrl.outputs.hip_ratio == 0.7
    assert c2.law is ctrl.law and c2.model is ctrl.model
