"""benchmarks/golden.py: how golden numbers are compared in the recorded environment and across versions."""

from __future__ import annotations

import copy

import numpy as np

from test_cli import GOLDEN, GOLDEN_QUICK

RUN = "run/lqr_lugre"


def _one():
    return {RUN: copy.deepcopy(GOLDEN_QUICK[RUN])}


def test_eigenvalues_are_compared_as_sets_not_in_lapack_order():
    z = np.array([-1.1 + 2.0j, -1.1 - 2.0j, -3.0, -0.5 + 0.1j, -0.5 - 0.1j])
    a, b = _one(), _one()
    a[RUN]["controller/closed_loop_eigenvalues"] = GOLDEN._complex(z)
    b[RUN]["controller/closed_loop_eigenvalues"] = GOLDEN._complex(z[[3, 0, 4, 2, 1]])
    assert GOLDEN.compare(a, b, 1e-9) == []
    # the conjugate pair's imaginary parts matter (real parts alone would not see this)
    b[RUN]["controller/closed_loop_eigenvalues"] = GOLDEN._complex(np.array([-1.1 + 2.5j, -1.1 - 2.5j, -3.0,
                                                                             -0.5 + 0.1j, -0.5 - 0.1j]))
    assert any("eigenvalue sets differ" in d for d in GOLDEN.compare(a, b, 1e-9, same_env=False))


def test_counters_are_exact_in_the_recorded_environment_and_skipped_across_versions():
    a, b = _one(), _one()
    b[RUN]["solver@n_steps"] = a[RUN]["solver@n_steps"] + 3
    assert any("n_steps" in d for d in GOLDEN.compare(a, b, 1e-9, same_env=True))
    skipped: list = []
    assert GOLDEN.compare(a, b, 1e-9, same_env=False, skipped=skipped) == []
    assert skipped == [f"{RUN}: solver@n_steps"]


def test_a_trajectory_is_compared_at_a_tolerance_derived_from_its_solver_rtol():
    a = _one()
    rtol = a[RUN]["solver@rtol"]
    x = np.asarray(a[RUN]["timeseries/state"]["samples"], float)
    scale = np.abs(x).max()
    for rel, expect_diff in ((0.3 * GOLDEN.SIM_FACTOR * rtol, False), (3 * GOLDEN.SIM_FACTOR * rtol, True)):
        b = _one()
        b[RUN]["timeseries/state"]["samples"][7] += rel * scale
        diffs = GOLDEN.compare(a, b, 1e-9, same_env=False)
        assert bool(diffs) is expect_diff, (rel, diffs)
        # in the recorded environment the same shift is a difference (refactors are checked bit for bit)
        assert GOLDEN.compare(a, b, 1e-9, same_env=True)


def test_statuses_are_compared_exactly_everywhere():
    a, b = _one(), _one()
    b[RUN]["solver@status"] = "diverged"
    assert GOLDEN.compare(a, b, 1e-9, same_env=False)


def test_the_environment_is_recorded_and_matched():
    env = GOLDEN.environment()
    assert {"python", "numpy", "scipy", "numba", "llvmlite"} <= set(env)
    assert GOLDEN.same_environment(dict(env), env)
    assert not GOLDEN.same_environment({**env, "scipy": "0.0"}, env)
    assert not GOLDEN.same_environment(None, env)  # a first-format file: unknown, compared across versions
