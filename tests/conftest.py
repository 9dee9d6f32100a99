"""Shared fixtures: models and their cycles, computed once per session."""
import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

import hybridgait as hg  # noqa: E402

# Property tests run with a fixed, derandomized profile so CI is reproducible;
# HYPOTHESIS_PROFILE=dev explores more (random) examples locally.
settings.register_profile("ci", max_examples=25, derandomize=True, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=200, deadline=None)
settings.load_profile(__import__("os").environ.get("HYPOTHESIS_PROFILE", "ci"))


def pytest_configure(config):
    """The coverage floor (pyproject addopts) is for the whole default suite: a run of
    chosen files or ``-k`` expressions would fall below it without anything being wrong."""
    whole = (config.args_source == pytest.Config.ArgsSource.TESTPATHS and not config.option.keyword
             and not config.getoption("deselect", None))
    cov = config.pluginmanager.get_plugin("_cov")
    if not whole and cov is not None:
        cov.options.cov_fail_under = None
    config._hybridgait_whole_suite = whole


def pytest_sessionstart(session):
    """Compile the fast backend's kernels on both cores before the whole suite runs.

    On a cold cache (a fresh CI machine) each model's kernels take 25-60 s to compile,
    one model after the other as the tests reach them; two processes compiling into
    the shared disk cache halve that.  On a warm cache it only loads them.  Skipped for
    partial runs (they would pay for models they do not use) and with
    ``HYBRIDGAIT_TEST_WARMUP=0``.
    """
    import os

    if not getattr(session.config, "_hybridgait_whole_suite", False):
        return
    if os.environ.get("HYBRIDGAIT_TEST_WARMUP", "1") == "0":
        return
    from hybridgait import fast

    if not fast.available():
        return
    import time

    from hybridgait.control import TwistingWalkingController
    from hybridgait.models import KneedWalker

    robot = hg.Biped7()
    items = [(robot, TwistingWalkingController(robot)), KneedWalker(), KneedWalker(stance_leg="lumped"),
             hg.CompassGait(), hg.SimplestWalker(), hg.RimlessWheel(), hg.AsymmetricCompassGait()]
    t = time.perf_counter()
    try:
        fast.warm_up_many(items, workers=2)
    except Exception as exc:  # noqa: BLE001 - only a head start: the tests compile what they use
        print(f"\nhybridgait: parallel warm-up of the fast kernels failed ({exc!r}); "
              "the tests compile them as they go")
        return
    print(f"\nhybridgait: fast kernels ready in {time.perf_counter() - t:.1f} s (2 processes)")


@pytest.fixture(scope="session")
def compass():
    return hg.CompassGait()


@pytest.fixture(scope="session")
def simplest():
    return hg.SimplestWalker(gamma=0.009)


@pytest.fixture(scope="session")
def simplest_cycle(simplest):
    return hg.find_limit_cycle(simplest)


@pytest.fixture(scope="session")
def compass_cycle(compass):
    return hg.find_limit_cycle(compass)


@pytest.fixture
def interrupt_after(monkeypatch):
    """``interrupt_after(module, name, n, once=False)``: replace ``module.name`` by a
    wrapper that raises KeyboardInterrupt (where a user's Ctrl-C lands: inside the
    computation) from its ``n``-th call on, or only at that call with ``once``."""
    def install(module, name, n, once=False):
        real, calls = getattr(module, name), {"n": 0}

        def wrapper(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] == n or (calls["n"] > n and not once):
                raise KeyboardInterrupt
            return real(*args, **kwargs)

        monkeypatch.setattr(module, name, wrapper)

    return install
