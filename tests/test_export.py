"""`fricctl export`: the C99 header compiled and evaluated, JSON and .mat read back, bad input refused.

The reference is the policy the simulation used: ``u = K x_d`` for the LQR and the designed
:class:`fricctl.design.noc.policy.NOCPolicy` for the NOC, each clipped to ±u_max.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fricctl.experiment.config import load_config
from fricctl.experiment.run import run_experiment
from fricctl.export import load_controller
from fricctl.io.store import write_run

ROOT = Path(__file__).resolve().parent.parent
U_MAX = 6.0

CASES = {  # name: (config, overrides)
    "lqr": (ROOT / "configs" / "lqr_lugre.yaml", ["simulation.t_final=0.2", f"controller.u_max={U_MAX}"]),
    "noc": (ROOT / "configs" / "paper" / "fig1_noc.yaml", ["simulation.t_final=0.2"]),
    # five design states: [p − p_ref, θ, v, ω, ẑ] (augmented LuGre design, z from the observer), p_ref ≠ 0
    "lqr5": (ROOT / "configs" / "paper" / "fig7_lugre_sqrt.yaml", ["simulation.t_final=0.2", "metrics.p_ref=0.1"]),
}


def _reference(res, X: np.ndarray) -> np.ndarray:
    """The simulation's own law on design states X (N, n)."""
    info = res.controller
    if info.policy is not None:
        u = np.asarray(info.policy(X))[:, 0]
    else:
        u = X @ np.asarray(info.arrays["K"])[0]
    u_max = res.config.controller.u_max
    return u if u_max is None else np.clip(u, -u_max, u_max)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export")
    out = {}
    for name, (config, sets) in CASES.items():
        res = run_experiment(load_config(config, sets)[0])
        path = write_run(folder / f"{name}.h5", res)
        out[name] = (path, res)
    return out


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (200, n)) * np.array([0.5, 0.4, 1.0, 2.0, 1e-3][:n])


def _compiler():
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


PROGRAM = r"""
#include <stdio.h>
#include "controller.h"
int main(void)
{
    double x[FRICCTL_N_STATES];
    for (;;) {
        for (int i = 0; i < FRICCTL_N_STATES; ++i) {
            if (scanf("%lf", &x[i]) != 1) {
                return 0;
            }
        }
        printf("%.17g\n", fricctl_policy(x));
    }
}
"""


@pytest.mark.parametrize("name", list(CASES))
def test_c_header_compiles_and_equals_the_python_policy(name, runs, cli, tmp_path):
    cc = _compiler()
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH: the C99 header is not compiled here")
    path, res = runs[name]
    header = tmp_path / "controller.h"
    r = cli("export", path, "--format", "c", "-o", header)
    assert r.rc == 0, r.err
    (tmp_path / "main.c").write_text(PROGRAM)
    exe = tmp_path / "policy"
    comp = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-o", str(exe),
                           str(tmp_path / "main.c")], capture_output=True, text=True, cwd=tmp_path, check=False)
    assert comp.returncode == 0, comp.stderr
    n = len(res.controller.attrs["design_states"])
    X = _states(n, seed=1)
    stdin = "\n".join(" ".join(repr(float(v)) for v in row) for row in X) + "\n"
    u_c = np.array(subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout.split(),
                   float)
    u_py = _reference(res, X)
    assert u_c.shape == u_py.shape == (200,)
    np.testing.assert_allclose(u_c, u_py, rtol=1e-12, atol=1e-12 * np.abs(u_py).max())
    if name == "lqr":  # the limit is in the header: some states saturate, at exactly ±u_max
        assert np.sum(np.abs(u_c) == U_MAX) > 10 and np.abs(u_c).max() == U_MAX
    elif name == "noc":
        assert np.abs(u_c).max() > 10  # no limit: large states give large forces


@pytest.mark.parametrize("name", list(CASES))
def test_json_and_mat_read_back(name, runs, cli, tmp_path):
    import scipy.io

    path, res = runs[name]
    for fmt in ("json", "mat"):
        r = cli("export", path, "--format", fmt, "-o", tmp_path / f"c.{fmt}")
        assert r.rc == 0, r.err
    doc = json.loads((tmp_path / "c.json").read_text())
    mat = scipy.io.loadmat(tmp_path / "c.mat", squeeze_me=False)
    K = np.asarray(res.controller.arrays["K"])
    np.testing.assert_array_equal(np.array(doc["gains"]["K"]), K[0])
    np.testing.assert_array_equal(mat["K"], K)
    names = ["p", "theta", "v", "omega", "z"][: K.shape[1]]
    assert doc["state"]["names"] == names and doc["state"]["units"][:2] == ["m", "rad"]
    assert doc["state"]["definition"][0] == "p - p_ref" and doc["p_ref"] == res.config.metrics.p_ref
    P = res.config.plant.to_params()  # the numbers the design used, the defaulted inertia J included
    assert doc["design"]["parameters"]["J"] == pytest.approx(P.J, rel=1e-15) and P.J > 0
    assert doc["sample_rate_hz"] is None and "continuous-time" in doc["sampling"]
    assert "u = K x_d" in doc["sign_convention"] and "python-control" in doc["sign_convention"]
    assert doc["design"]["model"] == res.config.controller.design.model
    assert doc["design"]["order"] == doc["controller"]["order"] == (5 if name == "noc" else 1)
    if name == "lqr5":
        assert doc["design"]["z_source"] == "observer" and "zhat'" in doc["design"]["z_note"]
    # per degree: the stored coefficients, exactly
    if name == "noc":
        pol = res.controller.policy
        assert [t["degree"] for t in doc["polynomial"]] == sorted(pol.u_terms)
        for t in doc["polynomial"]:
            ref = pol.u_terms[t["degree"]]
            np.testing.assert_array_equal(np.array(t["exponents"]), ref.exponents)
            np.testing.assert_array_equal(np.array(t["coefficients"]), np.asarray(ref.coeffs)[:, 0])
            np.testing.assert_array_equal(mat["u_terms"][0, 0][f"d{t['degree']}"][0, 0]["coefficients"][:, 0],
                                          np.asarray(ref.coeffs)[:, 0])
    assert doc["u_max"] == res.config.controller.u_max
    assert (mat["u_max"].size == 0) == (res.config.controller.u_max is None)
    # the JSON polynomial, evaluated independently, is the simulation's law
    X = _states(K.shape[1], seed=2)
    E = np.vstack([t["exponents"] for t in doc["polynomial"]])
    c = np.concatenate([t["coefficients"] for t in doc["polynomial"]])
    np.testing.assert_array_equal(E, mat["exponents"])
    np.testing.assert_array_equal(c, mat["coefficients"][:, 0])
    u = np.prod(X[:, None, :] ** E, axis=2) @ c
    if doc["u_max"] is not None:
        u = np.clip(u, -doc["u_max"], doc["u_max"])
    np.testing.assert_allclose(u, _reference(res, X), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(load_controller(path).policy(X), _reference(res, X), rtol=1e-12, atol=1e-12)


def test_stdout_and_default_output(runs, cli, tmp_path):
    path, _ = runs["lqr"]
    r = cli("export", path, "-f", "json", "-o", "-")
    assert r.rc == 0 and json.loads(r.out)["controller"]["kind"] == "lqr"
    copy = tmp_path / "run.h5"
    shutil.copyfile(path, copy)
    r = cli("export", copy, "--format", "c")
    assert r.rc == 0 and (tmp_path / "run.h").exists() and "written" in r.out


def _bad_inputs(runs, tmp_path, cli):
    """(argv, expected text): each must fail with one line, exit 2 and no file written."""
    lqr, _ = runs["lqr"]
    block = tmp_path / "block.h5"
    r = cli("run", ROOT / "configs" / "benchmarks" / "breakaway_block.yaml", "--set", "simulation.t_final=0.1",
            "-o", block, "-q")
    assert r.rc == 0, r.err
    sweep_def = tmp_path / "s.yaml"
    sweep_def.write_text(f"base: {ROOT / 'configs' / 'lqr_lugre.yaml'}\nset: {{simulation.t_final: 0.1}}\n"
                         f"axes: {{plant.initial.theta: [0.1]}}\nbatch: {{engine: scipy}}\n")
    sweep = tmp_path / "sweep.h5"
    assert cli("sweep", sweep_def, "-o", sweep, "-q").rc == 0
    folder = tmp_path / "folder"
    folder.mkdir()
    return [
        (["export", tmp_path / "missing.h5", "-f", "c", "-o", tmp_path / "out.h"], "file not found"),
        (["export", sweep, "-f", "json", "-o", tmp_path / "out.json"], "is a sweep result"),
        (["export", block, "-f", "c", "-o", tmp_path / "out.h"], "'open_loop' is not a state-feedback law"),
        (["export", lqr, "-f", "xml", "-o", tmp_path / "out.xml"], "unknown format"),
        (["export", lqr, "-f", "c", "-o", folder], "output path is a directory"),
        (["export", lqr, "-f", "mat", "-o", "-"], "binary"),
        (["export", lqr, "-f", "json", "-o", lqr], "is the result file itself"),
    ]


def test_bad_input_is_one_line_exit_2_and_writes_nothing(runs, cli, tmp_path):
    cases = _bad_inputs(runs, tmp_path, cli)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    lqr_bytes = runs["lqr"][0].read_bytes()
    for argv, expected in cases:
        r = cli(*argv)
        assert r.rc == 2, (argv, r.err)
        assert r.err.startswith("fricctl: error: ") and r.err.strip().count("\n") == 0, r.err
        assert expected in r.err, (expected, r.err)
        assert r.out == ""
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert runs["lqr"][0].read_bytes() == lqr_bytes
