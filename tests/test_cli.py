"""The ``hybridgait`` command line, end to end in subprocesses."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import hybridgait as hg
from hybridgait import cli


def run(*args, cwd=None):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-m", "hybridgait.cli", *map(str, args)], capture_output=True,
                         text=True, env=env, timeout=300, cwd=cwd)
    return out.returncode, out.stdout, out.stderr


def test_cycle_json_has_names_units_and_multipliers():
    rc, out, err = run("cycle", "compass", "--gamma", "0.05", "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["model"]["class"] == "CompassGait" and doc["model"]["parameters"]["gamma"] == 0.05
    assert doc["model"]["units"] == {"time": "s", "length": "m"}
    c = doc["cycle"]
    assert c["success"] and c["stable"]
    assert list(c["state"]) == ["th_st", "th_sw", "dth_st", "dth_sw"]
    ref = hg.find_limit_cycle(hg.CompassGait(gamma=0.05))
    assert c["step_time"] == pytest.approx(ref.step_time, rel=1e-9)
    assert max(m["abs"] for m in c["multipliers"]) == pytest.approx(ref.spectral_radius, rel=1e-7)
    # One period's energy budget: the slope pays for the impact.
    e = doc["energy"]
    assert e["unit"] == "J" and e["footfalls"] == 1
    assert e["cost_of_transport"] == pytest.approx(math.sin(0.05), rel=1e-8)
    assert e["impact_loss"] == pytest.approx(e["gravity_work"], rel=1e-8)


def test_simulate_animates_plots_and_saves(tmp_path):
    rc, out, err = run("simulate", "compass", "--steps", "2", "--start", "cycle", "--animate",
                       tmp_path / "walk.gif", "--plot", tmp_path / "walk.png", "--save",
                       tmp_path / "walk.npz", "--fps", "10", "--no-progress")
    assert rc == 0, err
    assert "wrote" in out and err == ""
    from PIL import Image

    with Image.open(tmp_path / "walk.gif") as im:
        assert im.n_frames >= 10
    assert (tmp_path / "walk.png").stat().st_size > 1000
    traj = hg.load(tmp_path / "walk.npz")
    assert traj.steps == 2 and traj.success and isinstance(traj.model, hg.CompassGait)
    # Two one-step pieces joined: impact times strictly increase, steps numbered 0, 1.
    assert [i.step for i in traj.heel_strikes] == [0, 1]
    assert np.all(np.diff(traj.t) >= 0)
    # The joined walk's energy budget is the saved trajectory's.
    budget = hg.analysis.energy_budget(traj)
    assert repr(budget) in out


def test_continue_and_sweep(tmp_path):
    rc, out, err = run("continue", "simplest", "--param", "gamma", "--to", "0.0105", "--step", "0.0005",
                       "--plot", tmp_path / "d.png", "--save", tmp_path / "b.json", "--json",
                       "--no-progress")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["status"] == "reached_stop" and doc["points"][-1]["value"] == pytest.approx(0.0105)
    assert (tmp_path / "d.png").exists() and hg.load(tmp_path / "b.json").param == "gamma"
    rc, out, err = run("sweep", "simplest", "--grid", "gamma=0.008:0.010:3", "--json",
                       "--out", tmp_path / "t.csv", "--no-progress", "--energetics")
    assert rc == 0, err
    rows = json.loads(out)["rows"]
    assert [r["gamma"] for r in rows] == pytest.approx([0.008, 0.009, 0.010])
    assert all(r["exists"] and r["stable"] for r in rows)
    assert [r["cost_of_transport"] for r in rows] == pytest.approx(np.sin([0.008, 0.009, 0.010]), rel=1e-8)
    assert (tmp_path / "t.csv").read_text().startswith("gamma,")


def test_backend_option_gives_the_reference_numbers(capsys):
    pytest.importorskip("numba")
    docs = []
    for backend in ("scipy", "fast"):
        assert cli.main(["cycle", "kneed", "--json", "--backend", backend]) == 0
        docs.append(json.loads(capsys.readouterr().out)["cycle"])
    ref, fast = docs
    assert fast["success"] and fast["step_time"] == pytest.approx(ref["step_time"], rel=1e-8)
    np.testing.assert_allclose(list(fast["state"].values()), list(ref["state"].values()), atol=1e-8)


def test_closed_loop_continue_and_sweep_of_the_biped(capsys):
    """biped7 on the command line is the closed loop of the default twisting controller:
    ``--param`` / ``--grid`` may name the controller's gait and law parameters, and the
    numbers are those of the Python API."""
    pytest.importorskip("numba")
    from hybridgait.analysis import closed_loop_guess, continue_cycles
    from hybridgait.control import PAPER_GAINS, TwistingWalkingController

    opts = ["--backend", "fast", "--rtol", "1e-9", "--newton", "1e-7", "--json", "--no-progress"]
    assert cli.main(["continue", "biped7", "--param", "k2[3]", "--to", "7.0", "--step", "0.5", *opts]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["param"] == "k2[3]" and doc["status"] == "reached_stop"
    assert doc["points"][-1]["value"] == 7.0 and all(p["stable"] for p in doc["points"])
    robot, tol = hg.Biped7(), hg.Tolerances(rtol=1e-9, atol=1e-10, newton=1e-7)  # as the CLI sets them
    ctrl = TwistingWalkingController(robot)
    start = hg.find_limit_cycle(robot, closed_loop_guess(robot, ctrl, tol=tol, backend="fast"),
                                controller=ctrl, tol=tol, backend="fast")
    br = continue_cycles(robot, "k2[3]", start=start, stop=7.0, step=0.5, controller=ctrl, tol=tol,
                         backend="fast", progress=False)
    assert [p["value"] for p in doc["points"]] == pytest.approx(list(br.values), abs=1e-12)
    assert doc["points"][-1]["step_time"] == pytest.approx(br.cycles[-1].step_time, rel=1e-9)

    assert cli.main(["sweep", "biped7", "--grid", "alpha=0.7,0.72", *opts]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["alpha"] for r in rows] == [0.7, 0.72] and all(r["exists"] for r in rows)
    for r in rows:
        c = TwistingWalkingController(robot, alpha=r["alpha"], gains=(PAPER_GAINS, PAPER_GAINS))
        x = np.array([r[n] for n in robot.state_names])
        step = hg.step_map(robot, x, controller=c, tol=tol, backend="fast")
        assert np.max(np.abs(step.state - x)) < 1e-8


def test_models_and_show(tmp_path):
    rc, out, err = run("models", "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["compass"]["parameters"]["mH"] == 10.0 and "gamma" in doc["simplest"]["parameters"]
    path = hg.save(hg.find_limit_cycle(hg.SimplestWalker()), tmp_path / "c.json")
    rc, out, err = run("show", path)
    assert rc == 0 and out.startswith("LimitCycle(") and "sqrt(l/g)" in out


def test_models_list_units_of_every_parameter():
    rc, out, err = run("models", "--json")
    assert rc == 0, err
    doc = json.loads(out)
    assert doc["compass"]["units"] == {"mH": "kg", "m": "kg", "a": "m", "b": "m", "gamma": "rad",
                                       "g": "m/s^2"}
    assert doc["kneed"]["units"]["mu"] == "1" and doc["kneed"]["units"]["stance_leg"] == ""
    # Every parameter of every model has a unit (a new field must be given one in cli.PARAM_UNITS).
    for name, info in doc.items():
        if info is not None:
            assert set(info["units"]) == set(info["parameters"]), name
            missing = [k for k, u in info["units"].items() if u is None]
            assert not missing, (name, missing)
    rc, out, err = run("models")
    assert rc == 0 and "--mH 10.0 [kg]" in out and "--g 9.81 [m/s^2]" in out and "--mu 2.0 [-]" in out


def test_save_to_hdf5(tmp_path):
    pytest.importorskip("h5py")
    rc, out, err = run("cycle", "simplest", "--save", tmp_path / "c.h5", "--json")
    assert rc == 0, err
    assert hg.load(tmp_path / "c.h5").model == hg.SimplestWalker()
    rc, out, err = run("show", tmp_path / "c.h5")
    assert rc == 0 and out.startswith("LimitCycle(")


@pytest.mark.parametrize("args, message", [
    (["cycle", "foo"], "unknown model 'foo'"),
    (["cycle", "compass", "--foo", "1"], "unknown option --foo"),
    (["cycle", "compass", "--gamma", "abc"], "invalid float value"),
    (["cycle", "compass", "--gamma", "3"], "gamma must be in (-pi/2, pi/2)"),
    (["cycle", "compass", "--mH", "-1"], "mH must be > 0"),
    (["cycle", "compass", "--rtol", "2"], "rtol must be in (0, 1)"),
    (["simulate", "compass", "--animate", "walk.avi"], "--animate must end in"),
    (["simulate", "compass", "--steps", "0"], "--steps must be >= 1"),
    (["simulate", "compass", "--x0", "1,2"], "x0 must have shape (4,)"),
    (["continue", "compass", "--param", "gamma"], "--to"),
    (["continue", "compass", "--param", "zeta", "--to", "1"], "--param must be a parameter"),
    (["continue", "biped7", "--param", "zeta", "--to", "1"],
     "--param must be a parameter of biped7 or of its controller: step_length, hip_ratio"),
    (["cycle", "compass", "--backend", "numba"], "invalid choice: 'numba'"),
    (["sweep", "simplest", "--grid", "gamma=1:2"], "--grid must be"),
    (["show", "missing.json"], "no such file"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_is_one_line_and_exit_2(args, message, tmp_path, monkeypatch, capsys):
    # In-process (the same main() the script runs); a few cases also in a subprocess below.
    monkeypatch.chdir(tmp_path)
    rc = cli.main(args)
    out, err = capsys.readouterr()
    assert rc == 2, (out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hybridgait: error:"), err
    assert message in lines[0]


@pytest.mark.parametrize("args", [["cycle", "compass", "--gamma", "3"], ["frobnicate"],
                                  ["simulate", "compass", "--x0", "1,2"]])
def test_bad_input_in_a_subprocess_has_no_traceback(args, tmp_path):
    rc, out, err = run(*args, cwd=tmp_path)
    assert rc == 2 and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("hybridgait: error:")


def test_unavailable_model_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.delattr(hg, "Biped7", raising=False)
    assert cli.main(["cycle", "biped7"]) == 2
    assert "is not available in this version" in capsys.readouterr().err


def test_failed_computation_exits_1(capsys):
    # Thrown backwards: the walker falls; the result is printed and the exit code is 1.
    assert cli.main(["simulate", "compass", "--x0", "0.3,-0.3,5,0", "--no-progress"]) == 1
    assert "fell" in capsys.readouterr().out


def test_terrain_matches_the_api_and_saves(tmp_path):
    from hybridgait.analysis import first_passage, gait_sensitivity_norm

    rc, out, err = run("terrain", "rimless", "--sigma", "0.01", "--walkers", "8", "--max-steps", "120",
                       "--seed", "2", "--save", tmp_path / "fp.json", "--json")
    assert rc == 0, err
    doc = json.loads(out)["first_passage"]
    model = hg.RimlessWheel()
    cycle = hg.find_limit_cycle(model)
    ref = first_passage(model, cycle, sigma=0.01, walkers=8, max_steps=120, seed=2)
    assert (doc["failures"], doc["attempts"]) == (ref.failures, ref.attempts)
    assert json.loads(out)["gait_sensitivity_norm"] == pytest.approx(
        gait_sensitivity_norm(model, cycle), rel=1e-9)
    assert json.loads(out)["gait_sensitivity_norm_floor_height"] == pytest.approx(
        gait_sensitivity_norm(model, cycle, disturbance="height"), rel=1e-9)
    saved = hg.load(tmp_path / "fp.json")
    np.testing.assert_array_equal(saved["first_passage"].steps, ref.steps)
    assert type(saved["first_passage"].model) is hg.RimlessWheel
    assert saved["cycle"].step_time == pytest.approx(cycle.step_time, rel=1e-9)
    assert saved["gait_sensitivity"].norm() == pytest.approx(json.loads(out)["gait_sensitivity_norm"])
    rc, out, err = run("terrain", "biped7", "--sigma", "0.01")
    assert rc == 2 and "passive slope walker" in err
    rc, out, err = run("terrain", "rimless", "--sigma", "-1")
    assert rc == 2 and "sigma must be" in err


def test_terrain_chain_matches_the_api(tmp_path):
    from hybridgait.analysis import DiscreteSlopes, first_passage, markov_mfpt

    rc, out, err = run("terrain", "rimless", "--sigma", "0.012", "--walkers", "4", "--max-steps", "50",
                       "--chain", "5", "--radius", "0.1", "--refine", "2", "--interpolation",
                       "nearest", "--no-progress", "--save", tmp_path / "t.npz", "--json")
    assert rc == 0, err
    doc = json.loads(out)["markov_chain"]
    model = hg.RimlessWheel()
    cycle = hg.find_limit_cycle(model)
    terrain = DiscreteSlopes.gaussian(0.012, 5)
    ref = markov_mfpt(model, cycle, terrain=terrain, radius=0.1, refine=2, interpolation="nearest")
    assert doc["mfpt"] == pytest.approx(ref.mfpt, rel=1e-9)
    assert (doc["mesh_size"], doc["ramps"], doc["interpolation"]) == (ref.mesh_size, 5, "nearest")
    assert doc["refinements"] == ref.refinements == len(doc["history"]) - 1
    assert [h["points"] for h in doc["history"]] == [h.points for h in ref.history]
    saved = hg.load(tmp_path / "t.npz")
    assert saved["markov_chain"].mfpt == pytest.approx(ref.mfpt, rel=1e-9)
    # Monte Carlo walked the same five ramps as the chain, for a like-for-like comparison.
    assert saved["first_passage"].terrain == terrain and json.loads(out)["first_passage"]["ramps"] == 5
    mc = first_passage(model, cycle, terrain=terrain, walkers=4, max_steps=50)
    np.testing.assert_array_equal(saved["first_passage"].steps, mc.steps)
    for bad, msg in [(["--chain", "1"], "--chain must be a number of ramps (floor steps) >= 2"),
                     (["--radius", "0.1"], "give --chain RAMPS too"),
                     (["--refine", "2"], "give --chain RAMPS too"),
                     (["--chain", "3", "--refine", "-1"], "--refine must be"),
                     (["--chain", "3", "--radius", "-1"], "--radius must be"),
                     (["--chain", "3", "--interpolation", "cubic"], "invalid choice")]:
        rc, out, err = run("terrain", "rimless", "--sigma", "0.012", *bad)
        assert rc == 2 and msg in err, (bad, err)
    rc, out, err = run("terrain", "rimless", "--sigma", "0")
    assert rc == 2 and "--sigma must be a number > 0" in err


def test_terrain_on_floor_steps_matches_the_api(tmp_path):
    # --floor-steps: Gaussian floor steps of SIGMA (model length units) on the nominal
    # slope, and with --chain the same discrete floor steps for Monte Carlo and chain.
    from hybridgait.analysis import DiscreteHeights, first_passage, markov_mfpt

    model = hg.RimlessWheel()
    cycle = hg.find_limit_cycle(model)
    rc, out, err = run("terrain", "rimless", "--sigma", "0.01", "--floor-steps", "--walkers", "6",
                       "--max-steps", "80", "--seed", "3", "--json")
    assert rc == 0, err
    doc = json.loads(out)["first_passage"]
    ref = first_passage(model, cycle, height_sigma=0.01, walkers=6, max_steps=80, seed=3)
    assert (doc["failures"], doc["attempts"]) == (ref.failures, ref.attempts)
    assert (doc["terrain"], doc["sigma"], doc["height_sigma"]) == ("floor_steps", 0.0, 0.01)
    rc, out, err = run("terrain", "rimless", "--sigma", "0.02", "--floor-steps", "--walkers", "6",
                       "--max-steps", "80", "--chain", "5", "--refine", "1", "--no-progress", "--json",
                       "--save", tmp_path / "floor.npz")
    assert rc == 0, err
    terrain = DiscreteHeights.gaussian(0.02, 5)
    chain = markov_mfpt(model, cycle, terrain=terrain, refine=1)
    mc = first_passage(model, cycle, terrain=terrain, walkers=6, max_steps=80)
    doc = json.loads(out)
    assert doc["markov_chain"]["mfpt"] == pytest.approx(chain.mfpt, rel=1e-9)
    assert doc["first_passage"]["attempts"] == mc.attempts
    assert doc["first_passage"]["height_sigma"] == pytest.approx(terrain.std, rel=1e-12)
    assert doc["markov_chain"]["terrain"] == doc["first_passage"]["terrain"] == "floor_steps"
    saved = hg.load(tmp_path / "floor.npz")
    assert saved["markov_chain"].terrain == terrain and saved["first_passage"].terrain == terrain
    assert saved["gait_sensitivity_floor_height"].disturbance == "height"
    rc, out, err = run("terrain", "rimless", "--sigma", "-1", "--floor-steps")
    assert rc == 2 and "model length units of floor height" in err


def test_terrain_on_slopes_and_floor_steps_matches_the_api():
    # --height-sigma adds Gaussian floor steps to the Gaussian slopes; with --chain N
    # both are discretized, N ramps x N floor steps (a DiscreteTerrain; 2 x 2 here, a
    # chain of 16 step maps per mesh point).
    from hybridgait.analysis import DiscreteHeights, DiscreteSlopes, DiscreteTerrain, first_passage, markov_mfpt

    model = hg.RimlessWheel()
    cycle = hg.find_limit_cycle(model)
    rc, out, err = run("terrain", "rimless", "--sigma", "0.008", "--height-sigma", "0.012", "--walkers", "6",
                       "--max-steps", "80", "--seed", "2", "--json")
    assert rc == 0, err
    doc = json.loads(out)["first_passage"]
    ref = first_passage(model, cycle, sigma=0.008, height_sigma=0.012, walkers=6, max_steps=80, seed=2)
    assert (doc["failures"], doc["attempts"]) == (ref.failures, ref.attempts)
    assert (doc["terrain"], doc["sigma"], doc["height_sigma"]) == ("slopes_and_floor_steps", 0.008, 0.012)
    rc, out, err = run("terrain", "rimless", "--sigma", "0.008", "--height-sigma", "0.012", "--walkers", "6",
                       "--max-steps", "80", "--chain", "2", "--refine", "0", "--no-progress", "--json")
    assert rc == 0, err
    terrain = DiscreteTerrain(DiscreteSlopes.gaussian(0.008, 2), DiscreteHeights.gaussian(0.012, 2))
    doc = json.loads(out)
    assert doc["markov_chain"]["mfpt"] == pytest.approx(markov_mfpt(model, cycle, terrain=terrain, refine=0).mfpt,
                                                        rel=1e-9)
    assert doc["first_passage"]["attempts"] == first_passage(model, cycle, terrain=terrain, walkers=6,
                                                             max_steps=80).attempts
    assert doc["markov_chain"]["terrain"] == "slopes_and_floor_steps"
    rc, out, err = run("terrain", "rimless", "--sigma", "0.01", "--height-sigma", "0.01", "--floor-steps")
    assert rc == 2 and "give one of them" in err
    rc, out, err = run("terrain", "rimless", "--sigma", "0.01", "--height-sigma", "-1")
    assert rc == 2 and "--height-sigma must be a number > 0" in err


def test_outputs_into_a_missing_directory_are_refused_before_computing(tmp_path):
    rc, out, err = run("cycle", "compass", "--save", tmp_path / "no_such_dir" / "c.json")
    assert rc == 2 and "does not exist" in err and out == ""
    assert not (tmp_path / "no_such_dir").exists()
    rc, out, err = run("cycle", "compass", "--save", tmp_path / "c.json")
    assert rc == 0 and out.rstrip().endswith(f"wrote {tmp_path / 'c.json'}")


def test_sweep_resumes_from_its_results_file_and_fails_without_cycles(tmp_path, capsys):
    """``--results-file`` makes a CLI sweep resumable (the rerun reads the finished lines
    and gives the same table); a file of another grid is refused (exit 2); a sweep in
    which no grid point has a cycle exits 1."""
    f = tmp_path / "lines.jsonl"
    args = ["sweep", "simplest", "--grid", "gamma=0.008:0.010:3", "--json", "--no-progress",
            "--results-file", str(f)]
    assert cli.main(args) == 0
    first = json.loads(capsys.readouterr().out)["rows"]
    stored = f.read_text()
    assert cli.main(args) == 0 and f.read_text() == stored  # nothing recomputed
    assert json.loads(capsys.readouterr().out)["rows"] == first
    other = ["sweep", "simplest", "--grid", "gamma=0.008:0.010:2", "--no-progress", "--results-file", str(f)]
    assert cli.main(other) == 2 and "another sweep" in capsys.readouterr().err
    assert cli.main(["sweep", "compass", "--grid", "gamma=0.4:0.5:2", "--no-progress"]) == 1
