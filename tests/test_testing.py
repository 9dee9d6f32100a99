"""hybridgait.testing: the cycle assertion and the golden-file pytest plugin."""
import dataclasses

import numpy as np
import pytest

import hybridgait as hg
from hybridgait.testing import assert_cycle_close, cycle_tolerances

pytest_plugins = ["pytester"]


def test_tolerances_follow_the_integration_tolerance(simplest_cycle):
    loose = cycle_tolerances(simplest_cycle, hg.Tolerances(rtol=1e-8, atol=1e-9, newton=1e-6))
    tight = cycle_tolerances(simplest_cycle)
    for key in tight:
        assert loose[key] > 10 * tight[key] > 0


def test_a_cycle_matches_itself_and_a_recomputation(simplest, simplest_cycle):
    assert_cycle_close(simplest_cycle, simplest_cycle)
    # From a perturbed guess, Newton lands on the same fixed point within the derived bound.
    again = hg.find_limit_cycle(simplest, simplest_cycle.state + np.array([1e-3, -1e-3, 2e-3, 0.0]))
    assert_cycle_close(again, simplest_cycle)


def test_differences_are_reported(simplest_cycle):
    tols = cycle_tolerances(simplest_cycle)
    moved = dataclasses.replace(simplest_cycle, state=simplest_cycle.state + [0, 0, 10 * tols["state"], 0])
    with pytest.raises(AssertionError, match="state dth_st"):
        assert_cycle_close(moved, simplest_cycle)
    m = simplest_cycle.multipliers.copy()
    m[0] += 1e-3
    with pytest.raises(AssertionError, match="multiplier 0"):
        assert_cycle_close(dataclasses.replace(simplest_cycle, multipliers=m), simplest_cycle)
    other = hg.find_limit_cycle(hg.SimplestWalker(gamma=0.0091))
    with pytest.raises(AssertionError, match="gamma = 0.0091"):
        assert_cycle_close(other, simplest_cycle)


def test_conjugate_order_does_not_matter(compass_cycle):
    swapped = dataclasses.replace(compass_cycle, multipliers=compass_cycle.multipliers[[1, 0, 2]])
    assert_cycle_close(swapped, compass_cycle)


GOLDEN_TEST = """
import hybridgait as hg

def test_gait(golden_cycle):
    golden_cycle(hg.find_limit_cycle(hg.SimplestWalker(gamma={gamma})))
"""


def test_plugin_stores_then_checks_then_regenerates(pytester, monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    pytester.makepyfile(test_user=GOLDEN_TEST.format(gamma=0.009))
    golden = pytester.path / "data" / "golden" / "test_gait.json"
    r = pytester.runpytest_inprocess("-p", "no:cacheprovider", "-rs")
    r.assert_outcomes(skipped=1)
    assert golden.exists() and "golden cycle written" in r.stdout.str()
    _, meta = hg.load(golden, with_metadata=True)
    assert meta["provenance"]["regenerate"].endswith("--hybridgait-regen")
    pytester.runpytest_inprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)
    # A changed gait fails against the stored one ...
    pytester.makepyfile(test_user=GOLDEN_TEST.format(gamma=0.0095))
    r = pytester.runpytest_inprocess("-p", "no:cacheprovider")
    r.assert_outcomes(failed=1)
    assert "model parameters differ from the reference" in r.stdout.str()
    # ... until it is regenerated on purpose.
    pytester.runpytest_inprocess("-p", "no:cacheprovider", "--hybridgait-regen").assert_outcomes(skipped=1)
    pytester.runpytest_inprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)


def test_regeneration_command_selects_a_slow_test(pytester, monkeypatch):
    """A golden test marked slow is deselected by a default run: its file's command
    says ``-m slow`` (and quotes the node id, which has brackets when parametrized)."""
    monkeypatch.delenv("CI", raising=False)
    pytester.makeini("[pytest]\nmarkers = slow: long\naddopts = -m 'not slow'\n")
    pytester.makepyfile(test_user="""
import pytest
import hybridgait as hg

@pytest.mark.slow
@pytest.mark.parametrize("gamma", [0.009])
def test_gait(golden_cycle, gamma):
    golden_cycle(hg.find_limit_cycle(hg.SimplestWalker(gamma=gamma)), "slow_gait")
""")
    pytester.runpytest_inprocess("-p", "no:cacheprovider", "-m", "slow").assert_outcomes(skipped=1)
    _, meta = hg.load(pytester.path / "data" / "golden" / "slow_gait.json", with_metadata=True)
    cmd = meta["provenance"]["regenerate"]
    assert cmd == "pytest 'test_user.py::test_gait[0.009]' -m slow --hybridgait-regen"
    # The command, run as written, selects the test and rewrites the file.
    import shlex
    args = shlex.split(cmd)[1:]
    pytester.runpytest_inprocess("-p", "no:cacheprovider", *args).assert_outcomes(skipped=1)


def test_missing_golden_file_fails_on_ci(pytester, monkeypatch):
    monkeypatch.setenv("CI", "true")
    pytester.makepyfile(test_user=GOLDEN_TEST.format(gamma=0.009))
    r = pytester.runpytest_inprocess("-p", "no:cacheprovider")
    r.assert_outcomes(failed=1)
    assert "missing on CI" in r.stdout.str()
