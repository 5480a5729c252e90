"""The Python API (fricctl.run / load / sweep, Run, Sweep): the same numbers and messages as the CLI."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fricctl
from fricctl.errors import (
    ConfigError,
    DesignError,
    FricctlError,
    ResultFileError,
    UserError,
)
from fricctl.experiment.config import Config, read_yaml, resolved_yaml, validate
from fricctl.io.runfile import read_run

ROOT = Path(__file__).resolve().parent.parent
LQR = ROOT / "configs" / "lqr_lugre.yaml"
SHORT = ["simulation.t_final=1.5"]


def _cli_metrics(cli, tmp_path, config, *sets) -> dict:
    out = tmp_path / "cli.h5"
    res = cli("run", config, "-o", out, "-q", *[a for s in sets for a in ("--set", s)])
    assert res.rc == 0, res.err
    return read_run(out).metrics


@pytest.fixture(scope="module")
def lqr_run():
    return fricctl.run(LQR, overrides=SHORT)


def _same(a, b) -> bool:
    """Equal, bit for bit; NaN (a metric that does not apply to the run, e.g. no breakaway) equals NaN."""
    return a == b or (isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b))


def _same_metrics(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)


def test_run_from_a_path_equals_the_cli_run(lqr_run, cli, tmp_path):
    cli_met = _cli_metrics(cli, tmp_path, LQR, *SHORT)
    assert lqr_run.metrics.keys() == cli_met.keys()
    for k, v in cli_met.items():
        assert _same(lqr_run.metrics[k], v), k  # same writer, same reader: bit for bit


def test_dict_and_config_give_the_same_run_as_the_file(lqr_run):
    data, _ = read_yaml(LQR)
    data["name"] = "lqr_lugre"
    by_dict = fricctl.run(data, overrides={"simulation.t_final": 1.5})
    cfg = validate({**data, "simulation": {"t_final": 1.5}})
    by_config = fricctl.run(cfg)
    for r in (by_dict, by_config):
        assert _same_metrics(r.metrics, lqr_run.metrics)
        np.testing.assert_array_equal(r.timeseries.to_numpy(), lqr_run.timeseries.to_numpy())
    # the run's config is the stored one: cfg with its derived defaults (J) written as the numbers used
    assert isinstance(by_config.config, Config) and resolved_yaml(by_config.config) == resolved_yaml(cfg)
    assert by_config.config.plant.J == cfg.plant.to_params().J


def test_timeseries_is_a_dataframe_with_named_columns_and_units(lqr_run):
    ts = lqr_run.timeseries
    assert ts.index.name == "t"
    assert list(ts.columns) == ["p", "theta", "v", "omega", "z", "u", "u_controller", "u_compensator", "friction", "stuck"]
    assert ts["stuck"].dtype == bool
    units = ts.attrs["units"]
    assert units["t"] == "s" and units["p"] == "m" and units["theta"] == "rad" and units["u"] == "N"
    assert units["omega"] == "rad/s" and units["friction"] == "N"
    assert ts.index[-1] == pytest.approx(1.5)
    # u = u_controller + u_compensator (no compensator, no limit)
    np.testing.assert_array_equal(ts["u"], ts["u_controller"] + ts["u_compensator"])


def test_controller_solver_and_config(lqr_run):
    c = lqr_run.controller
    assert c.kind == "lqr" and c.order == 1 and c.state_names == ["p", "theta", "v", "omega"]
    # docs/physics.md: default cart-pole, viscous design: K = [3.162, 35.98, 8.304, 6.956]
    np.testing.assert_allclose(c.K[0], [3.162, 35.98, 8.304, 6.956], atol=5e-3)
    # K = −R⁻¹BᵀP
    np.testing.assert_allclose(c.K, -np.linalg.solve(c.R, c.B.T @ c.P), rtol=1e-10)
    assert c.design["model"] == "viscous" and c.attrs["design_model"] == "viscous"
    s = lqr_run.solver
    assert s["status"] == "success" and s["method"] and s["rtol"] > 0 and s["atol"] > 0 and s["message"]
    assert lqr_run.config.plant.friction.model == "lugre"


def test_nothing_is_written_without_output(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = fricctl.run(LQR, overrides=["simulation.t_final=0.2"])
    assert r.path is None and list(tmp_path.iterdir()) == []
    out = tmp_path / "sub" / "r.h5"
    r2 = fricctl.run(LQR, overrides=["simulation.t_final=0.2"], output=out)
    assert r2.path == out and out.exists()
    assert _same_metrics(fricctl.load(out).metrics, r2.metrics) and _same_metrics(r2.metrics, r.metrics)
    saved = r.save(tmp_path / "saved.h5")
    assert _same_metrics(read_run(saved).metrics, r.metrics)


def test_config_errors_are_the_cli_line(cli, tmp_path):
    bad = {"plant": {"M": -1}}
    with pytest.raises(ConfigError) as exc:
        fricctl.run(bad)
    with pytest.raises(ConfigError) as direct:
        validate(bad)
    assert str(exc.value) == str(direct.value)
    assert "plant.M" in str(exc.value) and "\n" not in str(exc.value)
    # a file: exactly the CLI's line
    f = tmp_path / "bad.yaml"
    f.write_text("plant:\n  kind: cartpole\n  M: -1\n")
    res = cli("run", f, "-o", tmp_path / "x.h5")
    with pytest.raises(ConfigError) as from_file:
        fricctl.run(f)
    assert res.rc == 2 and res.err.strip() == f"fricctl: error: {from_file.value}"
    # an override: the CLI's line too
    res = cli("run", LQR, "--set", "plant.Mass=1", "-o", tmp_path / "x.h5")
    with pytest.raises(ConfigError) as over:
        fricctl.run(LQR, overrides=["plant.Mass=1"])
    assert res.err.strip() == f"fricctl: error: {over.value}"
    with pytest.raises(ConfigError, match="expected dotted.key=value"):
        fricctl.run(LQR, overrides=["nonsense"])
    with pytest.raises(ConfigError, match="unknown key"):
        fricctl.run({"plant": {"kind": "cartpole", "mass": 1}})


@pytest.mark.parametrize("bad", [
    {"plant": "cartpole"},                                   # a section that is not a mapping
    {"controller": {"kind": "pid"}},                         # an unknown kind
    {"simulation": {"t_final": "long"}},                     # a wrong type
    {"name": ""},                                            # a field validator
    {"controller": {"Q": [1, 2, 3]}},                        # a matrix of the wrong size
    {"plant": {"friction": {"model": "coulomb"}},            # a cross-field check (not a pydantic one)
     "controller": {"kind": "lqr", "design": {"model": "augmented"}}},
])
def test_no_raw_pydantic_error_leaks(bad):
    from pydantic import ValidationError

    with pytest.raises(ConfigError) as exc:
        fricctl.run(bad)
    assert not isinstance(exc.value, ValidationError) and exc.value.__cause__ is None
    assert str(exc.value).startswith("<config>: ") and "\n" not in str(exc.value)
    with pytest.raises(ConfigError):
        fricctl.run(LQR, overrides={k: v for k, v in bad.items() if k != "plant"} or {"plant.M": -1})


def test_design_error_and_output_errors_are_fricctl_errors(cli, tmp_path):
    sets = ["plant.g=1e307", "plant.M=1e300"]
    with pytest.raises(DesignError) as exc:
        fricctl.run(LQR, overrides=sets)
    res = cli("run", LQR, "-o", tmp_path / "x.h5", *[a for s in sets for a in ("--set", s)])
    assert res.err.strip() == f"fricctl: error: {exc.value}"
    with pytest.raises(UserError, match="output path is a directory"):
        fricctl.run(LQR, overrides=SHORT, output=tmp_path)
    with pytest.raises(ResultFileError, match="file not found"):
        fricctl.load(tmp_path / "missing.h5")
    with pytest.raises(FricctlError):
        fricctl.run(12)


def test_plot_is_a_figure_of_p_theta_u(lqr_run, tmp_path):
    fig = lqr_run.plot()
    axes = fig.get_axes()
    assert len(axes) == 3 and axes[-1].get_xlabel() == "t [s]"
    assert [a.get_ylabel() for a in axes] == ["p [m]", "θ [rad]", "u [N]"]
    np.testing.assert_array_equal(axes[1].get_lines()[0].get_ydata(), lqr_run.timeseries["theta"])
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000


def test_import_fricctl_is_light():
    code = ("import sys, fricctl; heavy = [m for m in ('numpy', 'pandas', 'matplotlib', 'pydantic', 'h5py') "
            "if m in sys.modules]; print(heavy); print(callable(fricctl.sweep), fricctl.__version__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True).stdout
    assert out.split("\n")[:2] == ["[]", "True 0.1.0"]
    # the CLI's start-up imports no numpy either (the controller registry included): it sets one BLAS thread,
    # which numpy reads once, when it is first imported (fricctl/cli/__init__.py)
    code = "import sys, fricctl.cli; print([m for m in ('numpy', 'pandas', 'matplotlib') if m in sys.modules])"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                          check=True).stdout.strip() == "[]"


BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: the AAD's identification fit (fricctl.control.aad.identify) over a 30 s window of 15 001 samples, as in
#: configs/lugre_aad.yaml; its least squares take dot products (BLAS ddot) over the window, which OpenBLAS splits
#: over its threads above 10 000 samples: measured on 2 cores, 5 of these 12 signals give other bits on 2 threads
_IDENTIFY = """
import os, sys
import fricctl.cli
import numpy as np
from fricctl.control.aad import identify
print(os.environ.get("OPENBLAS_NUM_THREADS"))
t = np.arange(30001) * 0.002
for seed in range(12):
    y = 0.8 * np.sin(2 * np.pi * 0.142 * t + 0.3) + 0.05 * np.random.default_rng(seed).standard_normal(t.size)
    r = identify(t, y, (30.0, 60.0), 1, 0.05, lowpass=50.0)
    print(r.frequencies_hz[0].hex(), r.phases[0].hex(), r.amplitudes[0].hex())
"""


def test_the_cli_computes_on_one_blas_thread():
    """``fricctl`` sets one BLAS thread before numpy is loaded, so its numbers are those of one thread.

    The merge of the controller registry (fbfa51a, reverted in 9678d66) imported numpy before the setting
    (fricctl/cli/reproduce.py → the registry → numpy): configs/lugre_aad.yaml's identification fit then ran on
    every core and its adapted run moved by up to 2e-6 relative, while the 3 s golden runs (1.5 s windows) saw
    nothing. Here: the identification fit after ``import fricctl.cli`` in a clean environment equals the one
    of a process told to use one thread (on a 1-core machine only the first check can fail)."""
    env = {k: v for k, v in os.environ.items() if k not in BLAS_VARS}
    out = subprocess.run([sys.executable, "-c", _IDENTIFY], capture_output=True, text=True, cwd=ROOT, env=env,
                         check=True).stdout.split("\n")
    assert out[0] == "1"
    one = subprocess.run([sys.executable, "-c", _IDENTIFY], capture_output=True, text=True, cwd=ROOT,
                         env={**env, **dict.fromkeys(BLAS_VARS, "1")}, check=True).stdout.split("\n")
    assert out == one


SWEEP = {"name": "api_sweep", "base": str(LQR), "set": {"simulation.t_final": 0.5},
         "axes": {"plant.initial.theta": [0.1, 0.2], "controller.kind": ["lqr", "noc"]},
         "batch": {"engine": "scipy"}}


def test_sweep_equals_the_cli_sweep_and_loads_back(cli, tmp_path):
    sw = fricctl.sweep(SWEEP, tmp_path / "api.h5")
    definition = tmp_path / "s.yaml"
    definition.write_text(json.dumps(SWEEP))  # JSON is YAML
    res = cli("sweep", definition, "-o", tmp_path / "cli.h5", "-q")
    assert res.rc == 0, res.err
    cli_table = fricctl.load(tmp_path / "cli.h5").table
    assert len(sw.table) == 4 and sw.kind == "grid"
    assert list(sw.axes) == ["plant.initial.theta", "controller.kind"]
    for col in ("ise_position", "cost", "control_energy", "plant.initial.theta"):
        np.testing.assert_array_equal(sw.table[col].to_numpy(), cli_table[col].to_numpy())
    assert isinstance(fricctl.load(tmp_path / "api.h5"), fricctl.Sweep)
    fig = sw.plot("ise_position", "theta")
    lines = fig.get_axes()[0].get_lines()
    assert len(lines) == 2 and sorted(ln.get_label() for ln in lines) == ["controller LQR", "controller NOC"]
    assert fig.get_axes()[0].get_xlabel() == "initial pole angle θ0 [rad]"  # registry names, no dotted keys
    with pytest.raises(UserError, match="no axis 'nope'"):
        sw.plot("ise_position", "nope")
    # the same call again resumes: nothing is recomputed
    again = fricctl.sweep(SWEEP, tmp_path / "api.h5")
    assert again.attrs["outcome"]["n_run"] == 0 and again.attrs["outcome"]["n_kept"] == 4


def test_sweep_errors_are_one_line(tmp_path):
    with pytest.raises(ConfigError) as exc:
        fricctl.sweep({**SWEEP, "axes": "nope"}, tmp_path / "x.h5")
    assert str(exc.value) == "<sweep>: axes must be a mapping of dotted.field: values"
    with pytest.raises(UserError, match="--workers -1"):
        fricctl.sweep(SWEEP, tmp_path / "x.h5", workers=-1)
    assert not (tmp_path / "x.h5").exists()


def test_example_matches_the_cli(cli, tmp_path):
    """examples/quickstart.py through the API, against `fricctl run` of the same config."""
    out = tmp_path / "example"
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "quickstart.py"), str(out)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    printed = {}
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2:
            printed[parts[0]] = parts[1]
    assert {"stabilized", "ise_position", "cost"} <= printed.keys()
    cli_met = _cli_metrics(cli, tmp_path, LQR, "simulation.t_final=5")
    for key, text in printed.items():
        want = cli_met[key]
        got = text == "True" if isinstance(want, bool) else float(text)
        assert got == pytest.approx(want, rel=1e-12, abs=0), key
    assert (out / "lqr_lugre.png").stat().st_size > 1000 and (out / "lqr_lugre.h").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cli.h5", "example"]
