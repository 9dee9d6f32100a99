"""``continue_cycles`` on the 7-link biped's closed loop (``controller=``): in a gait
parameter of the controller (``TwistingWalkingController.with_outputs``) and in a
parameter of the plant (``with_plant``: an exact-model controller follows the plant, a
controller with its own model keeps it)."""
import numpy as np
import pytest

import hybridgait as hg
from hybridgait.analysis import continue_cycles
from hybridgait.control import PAPER_GAINS, TwistingWalkingController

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
    with pytest.raises(ValueError, match="gait parameters .*step_length.*law .*alpha.* or a parameter of the plant .*m3"):
        continue_cycles(robot, "gains", start=cycle, stop=21.0, controller=ctrl, backend="fast")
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


def _residual(model, controller, x):
    """``|P(x) - x|`` of the closed loop's step map (full state)."""
    r = hg.step_map(model, x, controller=controller, tol=TOL, backend="fast")
    assert r.success, r.message
    return float(np.max(np.abs(r.state - x)))


def test_branch_in_a_plant_mass_follows_the_plant_with_an_exact_model(closed_loop):
    """The default controller (no ``controller_model``) stays exact as the torso mass
    changes: each point is a cycle of a controller built from scratch for that plant,
    and not one of the controller that kept the start model (which would be a model
    error growing along the branch)."""
    robot, ctrl, cycle = closed_loop
    br = continue_cycles(robot, "m3", start=cycle, stop=21.0, step=0.5, controller=ctrl, tol=TOL,
                         backend="fast", detect=False)
    assert br.success and br.values[-1] == 21.0 and len(br.values) >= 3
    for value, c in zip(br.values, br.cycles):
        plant = hg.Biped7(m3=value)
        assert c.success and _residual(plant, TwistingWalkingController(plant), c.state) < 1e-8
    plant = hg.Biped7(m3=21.0)
    kept = TwistingWalkingController(plant, controller_model=robot)
    assert _residual(plant, kept, br.cycles[-1].state) > 1e-4


def test_branch_in_a_plant_mass_keeps_a_deliberate_model_error(closed_loop):
    """A controller built with its own ``controller_model`` keeps it along the branch
    (the model error of the paper's section 4 grows with the plant's torso mass)."""
    robot = closed_loop[0]
    wrong = hg.Biped7(m1=10.1, m3=20.4)
    ctrl = TwistingWalkingController(robot, controller_model=wrong)
    x = ctrl.start_state()
    for _ in range(4):
        x = hg.step_map(robot, x, controller=ctrl, tol=TOL, backend="fast").state
    start = hg.find_limit_cycle(robot, x, controller=ctrl, tol=TOL, backend="fast")
    br = continue_cycles(robot, "m3", start=start, stop=21.0, step=0.5, controller=ctrl, tol=TOL,
                         backend="fast", detect=False)
    assert br.success
    plant = hg.Biped7(m3=21.0)
    end = br.cycles[-1]
    assert _residual(plant, TwistingWalkingController(plant, controller_model=wrong), end.state) < 1e-8
    assert _residual(plant, TwistingWalkingController(plant), end.state) > 1e-4
    # The model error moves the gait (with the exact model the step time stays put).
    assert abs(end.step_time - start.step_time) > 1e-3


def test_branch_in_the_shank_length_on_both_legs_with_a_setter(closed_loop):
    """Leg lengths enter the section (the swing shank angle of the lift) and, since the
    legs swap roles at every touchdown, must change on both legs (``l1`` and ``l5``,
    with a ``setter``): each point's cycle is a full-state fixed point of its plant."""
    robot, ctrl, cycle = closed_loop

    def shanks(model, values):
        return model.with_params(l1=values["l1"], l5=values["l1"])

    br = continue_cycles(robot, "l1", start=cycle, stop=0.26, step=0.005, controller=ctrl, tol=TOL,
                         backend="fast", detect=False, setter=shanks)
    assert br.success and br.values[-1] == 0.26
    for value, c in zip(br.values, br.cycles):
        plant = hg.Biped7(l1=value, l5=value)
        assert _residual(plant, TwistingWalkingController(plant), c.state) < 1e-8


def test_with_plant(closed_loop):
    robot, ctrl, _ = closed_loop
    plant = hg.Biped7(m3=21.0)
    follow = ctrl.with_plant(plant)
    assert follow.model is plant and follow.controller_model is plant
    assert follow.law is ctrl.law and follow.outputs == ctrl.outputs
    wrong = hg.Biped7(m1=10.1)
    keep = TwistingWalkingController(robot, controller_model=wrong).with_plant(plant)
    assert keep.model is plant and keep.controller_model is wrong
    assert ctrl.with_plant(plant, controller_model=wrong).controller_model is wrong
    with pytest.raises(ValueError, match="plant must be a Biped7"):
        ctrl.with_plant(hg.CompassGait())
    with pytest.raises(ValueError, match="controller_model must be a Biped7"):
        ctrl.with_plant(plant, controller_model="exact")


def test_branch_in_the_exponent_of_the_finite_time_law(closed_loop):
    """``alpha`` of eq. (20), a scalar parameter of the law (``with_law_params``): each
    point is a cycle of a controller built from scratch with that exponent."""
    robot, ctrl, cycle = closed_loop
    gains = tuple(f"k{j}[{i}]" for j in (1, 2) for i in range(6))
    assert ctrl.law_parameters() == gains + ("alpha", "smoothing", "gain_scale")
    br = continue_cycles(robot, "alpha", start=cycle, stop=0.75, step=0.02, controller=ctrl, tol=TOL,
                         backend="fast", detect=False)
    assert br.success and br.values[-1] == 0.75 and len(br.values) >= 3
    for value, c in zip(br.values, br.cycles):
        assert _residual(robot, TwistingWalkingController(robot, alpha=value), c.state) < 1e-8
    # The exponent moves the gait: the last cycle is not the first one's.
    assert np.max(np.abs(br.cycles[-1].state - cycle.state)) > 1e-6
    c2 = ctrl.with_law_params(alpha=0.8)
    assert c2.law.alpha == 0.8 and ctrl.law.alpha == 0.7 and c2.outputs is ctrl.outputs
    with pytest.raises(ValueError, match=r"'k1' is not a parameter of the law FiniteTimeLaw \(k1 is "
                       r"given per output.*allowed: k1\[0\]"):
        ctrl.with_law_params(k1=1.0)
    with pytest.raises(ValueError, match=r"'k1\[6\]' is not a parameter"):
        ctrl.with_law_params(**{"k1[6]": 1.0})
    with pytest.raises(ValueError, match="alpha must be in"):
        ctrl.with_law_params(alpha=1.5)


def test_branch_in_one_outputs_gain(closed_loop):
    """A component of a per-output gain (``"k2[3]"``, the gain of eq. 20 on
    ``y4 = q2``, the support thigh): each point is a cycle of a controller built from
    scratch with that gain, the other eleven gains the paper's."""
    robot, ctrl, cycle = closed_loop
    assert ctrl.law_parameter("k2[3]") == PAPER_GAINS[3]
    br = continue_cycles(robot, "k2[3]", start=cycle, stop=8.0, step=0.6, controller=ctrl, tol=TOL,
                         backend="fast", detect=False)
    assert br.success and br.values[-1] == 8.0 and len(br.values) >= 3
    for value, c in zip(br.values, br.cycles):
        k2 = PAPER_GAINS[:3] + (value,) + PAPER_GAINS[4:]
        assert _residual(robot, TwistingWalkingController(robot, gains=(PAPER_GAINS, k2)), c.state) < 1e-8
    assert np.max(np.abs(br.cycles[-1].state - cycle.state)) > 1e-6
    changed = ctrl.with_law_params(**{"k2[3]": 8.0, "k2[5]": 30.0, "alpha": 0.75})
    np.testing.assert_array_equal(changed.law.k2, (2.5, 2.5, 2.5, 8.0, 2.5, 30.0))
    np.testing.assert_array_equal(ctrl.law.k2, PAPER_GAINS)  # the original is untouched
    assert changed.law.alpha == 0.75 and changed.law_parameter("k2[5]") == 30.0
    with pytest.raises(ValueError, match="k2 must be a positive number"):
        ctrl.with_law_params(**{"k2[3]": -1.0})


def test_branch_in_the_gain_scale(closed_loop):
    """``gain_scale``: every gain of eq. (20) times one factor (the scan of
    docs/biped7.md, ``k1 = k2 = c PAPER_GAINS``), continued: each point is a cycle of a
    controller built from scratch with the scaled gains."""
    robot, ctrl, cycle = closed_loop
    assert ctrl.law_parameters()[-1] == "gain_scale" and ctrl.law_parameter("gain_scale") == 1.0
    br = continue_cycles(robot, "gain_scale", start=cycle, stop=1.3, step=0.1, controller=ctrl, tol=TOL,
                         backend="fast", detect=False)
    assert br.success and br.values[-1] == 1.3 and len(br.values) >= 3
    for value, c in zip(br.values, br.cycles):
        k = value * np.array(PAPER_GAINS)
        assert _residual(robot, TwistingWalkingController(robot, gains=(k, k)), c.state) < 1e-8
    # Stiffer gains contract faster (docs/biped7.md: spectral radius 0.127 at x1, 0.033 at x1.5).
    assert br.cycles[-1].spectral_radius < br.cycles[0].spectral_radius
    doubled = ctrl.with_law_params(gain_scale=2.0)
    np.testing.assert_array_equal(doubled.law.k1, 2 * np.array(PAPER_GAINS))
    assert doubled.gain_scale == 2.0 and ctrl.gain_scale == 1.0
    # The scale is relative to the law the controller was built with, not cumulative.
    np.testing.assert_array_equal(doubled.with_law_params(gain_scale=0.5).law.k2, 0.5 * np.array(PAPER_GAINS))
    assert doubled.with_outputs(step_length=0.152).gain_scale == 2.0
    with pytest.raises(ValueError, match="gain_scale must be a finite number > 0"):
        ctrl.with_law_params(gain_scale=0.0)
    with pytest.raises(ValueError, match="cannot change in one call"):
        ctrl.with_law_params(gain_scale=2.0, **{"k2[3]": 8.0})
