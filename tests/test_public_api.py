"""Every public function is exercised by the default suite.

Functions whose main use is in long examples (plots of branches, diagrams, basins;
biped figures) get a small real call here, with assertions on what they return, so
no public function goes untested (docs/testing.md).
"""
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import hybridgait as hg
from hybridgait import plotting
from hybridgait.analysis import basin_of_attraction, bifurcation_diagram, continue_cycles, sweep
from hybridgait.plotting import bifurcation as pb
from hybridgait.plotting import kneed as pk


@pytest.fixture(scope="module")
def simplest_branch(simplest_cycle, simplest):
    return continue_cycles(simplest, "gamma", start=simplest_cycle, stop=0.0155, step=2e-3)


def test_branch_plots_and_reprs(simplest_branch):
    b = simplest_branch
    assert b.bifurcations and "period_doubling" in repr(b.bifurcations[0])
    assert "Branch" in repr(b)
    for fn in (pb.plot_branch, pb.plot_bifurcations):
        ax = fn(b, "step_time")
        assert ax.lines or ax.collections
    ax = pb.plot_multipliers(b)
    assert ax.lines or ax.collections
    assert b.plot() is not None
    plt.close("all")


def test_diagram_plot(simplest):
    d = bifurcation_diagram(simplest, "gamma", [0.009, 0.016], transient=20, record=4)
    ax = pb.plot_diagram(d, "step_length")
    assert ax.collections
    assert d.plot() is not None
    plt.close("all")


def test_stability_map_plot(simplest):
    table = sweep(simplest, {"gamma": [0.008, 0.01]}, executor=None, progress=False)
    ax = pb.plot_stability_map(table.assign(dummy=1.0), "gamma", "dummy")
    assert ax is not None
    plt.close("all")


def test_basin_counts_and_plots(compass, compass_cycle):
    basin = basin_of_attraction(compass, compass_cycle, n=(3, 3), steps=15, max_workers=1)
    counts = basin.counts()
    assert sum(counts.values()) == 9
    assert pb.plot_basin(basin) is not None and basin.plot() is not None
    plt.close("all")


def test_step_result_speed_and_html(compass, compass_cycle):
    r = hg.step_map(compass, compass_cycle.state)
    assert r.speed == pytest.approx(r.step_length / r.step_time)
    assert "<table" in r._repr_html_()


def test_step_jacobian_speed(compass, compass_cycle):
    from hybridgait.analysis.jacobian import step_jacobian

    sj = step_jacobian(compass, compass_cycle.state)
    assert sj.speed == pytest.approx(compass_cycle.speed, rel=1e-8)


def test_trajectory_plots(compass, compass_cycle):
    traj = hg.simulate(compass, compass_cycle.state, steps=2)
    assert plotting.plot_snapshots(compass, traj, n=4).lines
    assert plotting.plot_geometry(compass).lines
    plt.close("all")


def test_simplest_walker_helpers(simplest_cycle):
    g = hg.SimplestWalker.to_garcia(simplest_cycle.state)
    assert g[1] == pytest.approx(2 * g[0])  # phi = 2 theta just after heel strike
    np.testing.assert_allclose(hg.SimplestWalker.from_garcia(g), simplest_cycle.state)
    with pytest.raises(ValueError, match="dimensionless"):
        hg.SimplestWalker().scaled(2.0)
    assert hg.SimplestWalker().max_step_time > 0


def test_rimless_wheel_scaled_and_points():
    w = hg.RimlessWheel(I=0.1)
    big = w.scaled(4.0)
    assert big.l == 4.0 and big.I == pytest.approx(1.6)  # inertia scales with length^2
    pts = w.points([0.1, 0.0])
    assert np.linalg.norm(pts["hub"] - pts["stance_foot"]) == pytest.approx(w.l)
    assert np.linalg.norm(pts["front_foot"] - pts["hub"]) == pytest.approx(w.l)


def test_kneed_walker_conversions():
    m = hg.KneedWalker()
    c = hg.find_limit_cycle(m)
    traj = hg.simulate(m, c.state, steps=1)
    phys = m.physical_trajectory(traj)
    assert phys.t[-1] == pytest.approx(traj.t[-1] * m.time_scale)
    assert m.speed_scale == pytest.approx(math.sqrt(m.g * m.a1))
    pts = m.points(c.state)
    assert set(m.links[0]) <= set(pts)
    ax = pk.plot_kneed_time_series(traj)
    axes = pk.plot_kneed_phase_planes(traj)
    assert ax is not None and axes is not None
    plt.close("all")


def test_kneed_physical_setter():
    from hybridgait.analysis.setters import KneedPhysical

    m = hg.KneedWalker()
    setter = KneedPhysical()
    assert "KneedPhysical" in repr(setter)
    assert setter.base(m, "mc") > 0
    heavier = setter(m, {"mc": 2 * setter.base(m, "mc")})
    assert heavier.mu == pytest.approx(2 * m.mu)


def test_default_executor_and_progress():
    from hybridgait._progress import have_tqdm
    from hybridgait.analysis.sweep import default_executor

    ex = default_executor(max_workers=1)
    try:
        assert ex.submit(pow, 2, 3).result() == 8
    finally:
        ex.shutdown()
    assert isinstance(have_tqdm(), bool)


def test_external_force_impulse():
    from hybridgait.hybrid.forces import ExternalForce

    f = ExternalForce("torso_com", (66.0, 0.0), t_start=6.6, duration=0.1)
    np.testing.assert_allclose(f.impulse, [6.6, 0.0])


def test_biped7_plots_and_kinematics():
    from hybridgait.control import TwistingWalkingController
    from hybridgait.plotting import biped7 as pbi

    robot = hg.Biped7()
    ctrl = TwistingWalkingController(robot)
    assert "TwistingWalkingController" in repr(ctrl)
    x0 = ctrl.start_state()
    P, J, bias = robot.point_kinematics("torso_com", x0[:6], x0[6:])
    assert P.shape == (2,) and J.shape == (2, 6)
    np.testing.assert_allclose(bias, 0.0, atol=1e-15)  # dJ/dt dq vanishes at rest
    traj = hg.simulate(robot, x0, steps=1, controller=ctrl, tol=hg.Tolerances(rtol=1e-7, atol=1e-9))
    assert traj.success, traj.message
    for fn in (pbi.plot_outputs, pbi.plot_states, pbi.plot_leg_phase):
        assert fn(traj) is not None
    assert pbi.plot_cop(traj, robot) is not None
    plt.close("all")


def test_paper_scenario_helpers():
    from hybridgait.control.scenarios import paper_controller, section4_walk

    robot = hg.Biped7()
    ctrl = paper_controller(robot)
    assert ctrl.controller_model != robot  # the 1 % model error
    _, _, traj = section4_walk(0, steps=1, tol=hg.Tolerances(rtol=1e-7, atol=1e-9))
    assert traj.success and traj.steps == 1


def test_fast_batch_and_warm_up(compass, compass_cycle):
    fast = pytest.importorskip("hybridgait.fast")
    if not fast.available():
        pytest.skip("numba not installed")
    assert fast.warm_up(compass) >= 0.0
    res = fast.step_map_batch(compass, np.array([compass_cycle.state] * 3), steps=2, keep=1,
                              workers=1)
    assert np.all(res.success)
    np.testing.assert_allclose(res.states[:, -1, :], np.tile(compass_cycle.state, (3, 1)), atol=1e-8)


def test_walker_base_defaults():
    from dataclasses import dataclass

    from hybridgait.models.base import Walker

    @dataclass(frozen=True)
    class Toy(Walker):
        gamma: float = 0.0

    assert Toy().max_step_time == 20.0
    with pytest.raises(ValueError, match="passive"):
        Toy().hybrid_system(controller=object())


def test_planar_system_kinematic_helpers():
    import sympy as sp

    from hybridgait.symbolic.builders import compass_gait as cg

    s = cg.system()
    assert s.point("stance_foot") == sp.zeros(2, 1)
    assert sp.simplify(s.total_mass - (cg.mH + 2 * cg.m)) == 0
    com = s.centre_of_mass()
    q = {cg.th_st: 0.0, cg.th_sw: 0.0, cg.a: 0.5, cg.b: 0.5, cg.mH: 10.0, cg.m: 5.0}
    # Both legs vertical: the centre of mass is on the normal, at (mH l + m a + m a) / M.
    assert float(com[0].subs(q)) == pytest.approx(0.0)
    assert float(com[1].subs(q)) == pytest.approx((10 * 1.0 + 5 * 0.5 + 5 * 0.5) / 20)
    # Hip acceleration bias dJ/dt dq of a point on a circle of radius l: centripetal, l w^2.
    jd = s.point_jdot_dq("hip")
    vals = {cg.th_st: 0.0, cg.a: 0.5, cg.b: 0.5, s.dq[0]: 2.0, s.dq[1]: 0.0}
    assert float(jd[1].subs(vals)) == pytest.approx(-1.0 * 2.0 ** 2)


def test_generate_check_mode_reports_fresh_modules():
    from hybridgait.symbolic import generate

    assert generate.main(["rimless_wheel", "--check"]) == 0


def test_kneed_physical_setter_varies_the_model_it_is_given():
    """Without base quantities the setter varies the walker it is handed (its masses,
    lengths, stance-leg variant and heel strike), not the paper's example."""
    from hybridgait.analysis.setters import KneedPhysical

    hsu = hg.KneedWalker.from_physical(mc=0.5, m2=0.5, m3=0.05, a2=0.175, b2=0.325, a3=0.375,
                                       b3=0.125, gamma=0.0504, stance_leg="lumped")
    for k, v in dict(mc=0.5, m2=0.5, m3=0.05, a2=0.175, b2=0.325, a3=0.375, b3=0.125).items():
        assert hsu.physical_params[k] == pytest.approx(v, rel=1e-13)
    setter = KneedPhysical()
    same = setter(hsu, {})
    assert same.stance_leg == "lumped" and same.heel_strike == hsu.heel_strike
    np.testing.assert_allclose(same.p, hsu.p, rtol=1e-13)
    assert setter.base(hsu, "mc") == pytest.approx(0.5)
    heavier = setter(hsu, {"mc": 1.0})
    assert heavier.mu == pytest.approx(2 * hsu.mu) and heavier.mu1 == pytest.approx(hsu.mu1)
    assert KneedPhysical(options={"stance_leg": "segmented"})(hsu, {}).stance_leg == "segmented"
    assert KneedPhysical(mc=2.0)(hsu, {}).mu == pytest.approx(4 * hsu.mu)
    with pytest.raises(ValueError, match="unknown physical"):
        KneedPhysical(mass=1.0)
    with pytest.raises(ValueError, match="options"):
        KneedPhysical(options={"gamma": 0.1})


def test_figure_files_keep_the_backend_of_a_process_with_pyplot(tmp_path):
    """The file writers of the command line select Agg only in a process without
    pyplot; here (pyplot imported by the test) the backend is not switched, and the
    figure is closed even when saving fails."""
    import matplotlib

    from hybridgait.plotting.files import save_cycle_figure

    cycle = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.009))
    before, figures = matplotlib.get_backend(), plt.get_fignums()
    save_cycle_figure(cycle, tmp_path / "cycle.png")
    assert (tmp_path / "cycle.png").stat().st_size > 0
    assert matplotlib.get_backend() == before and plt.get_fignums() == figures
    with pytest.raises(ValueError):
        save_cycle_figure(cycle, tmp_path / "cycle.unknown-format")
    assert plt.get_fignums() == figures
