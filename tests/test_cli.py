"""`fricctl run / validate / schema`: results written, bad input refused with one line, exit 2."""

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from fricctl.cli import main

def _is_sweep(p: Path) -> bool:
    """A sweep definition outside configs/sweeps (e.g. configs/benchmarks/compensators.yaml): it has axes."""
    import yaml

    return "axes" in (yaml.safe_load(p.read_text()) or {})


CONFIGS = sorted(p for p in Path("configs").rglob("*.yaml") if "sweeps" not in p.parts and not _is_sweep(p))
#: every file under configs/, sweep files included: each must pass `fricctl validate`
ALL_CONFIGS = sorted(Path("configs").rglob("*.yaml"))


def _golden_module():
    """benchmarks/golden.py: the golden-number extractor and comparison (loaded by path)."""
    import importlib.util

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "golden.py"
    spec = importlib.util.spec_from_file_location("fricctl_golden", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GOLDEN = _golden_module()
GOLDEN_QUICK, GOLDEN_ENV = GOLDEN.load_file(Path(__file__).resolve().parent / "golden" / "quick.json")
#: bit for bit (1e-9) where the installed versions are the recorded ones; at tolerances derived from each
#: number's solver settings where they are not (benchmarks/golden.py: tolerance)
GOLDEN_SAME_ENV = GOLDEN.same_environment(GOLDEN_ENV)


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_run_writes_complete_result(tmp_path, capsys):
    out = tmp_path / "deep" / "dir" / "r.h5"  # missing parents are created
    code, so, se = run_cli(["run", "configs/paper/fig2_lqr_coulomb.yaml", "-o", out,
                            "--set", "simulation.t_final=3"], capsys)
    assert code == 0, se
    assert "limit cycle p" in so and str(out) in so
    with h5py.File(out) as f:
        for a in ("fricctl_version", "created", "config_sha256", "versions", "layout_version", "git_commit"):
            assert a in f.attrs
        assert "t_final: 3.0" in f["config"][()].decode()
        ts = f["timeseries"]
        n = ts["time"].shape[0]
        assert ts["state"].shape == (n, 4) and list(ts["state"].attrs["names"]) == ["p", "theta", "v", "omega"]
        assert ts["u"].shape == (n,) and ts["friction"].shape == (n,)
        assert f["controller/K"].shape == (1, 4) and f["controller/A"].shape == (4, 4)
        m = f["metrics"].attrs
        for k in ("ise_position", "ise_angle", "cost", "control_energy", "steady_state_error", "lc_amplitude",
                  "lc_frequency_hz", "stabilized"):
            assert k in m
        s = f["solver"].attrs
        for k in ("method", "rtol", "atol", "nfev", "status", "message"):
            assert k in s
        # the stored gain is the gain that was applied: u = K x at every sample
        X = ts["state"][:]
        np.testing.assert_allclose(ts["u"][:], X @ f["controller/K"][0], rtol=1e-9, atol=1e-12)
    assert not list(out.parent.glob("*.tmp-*"))


@pytest.mark.parametrize("cfg", ALL_CONFIGS, ids=lambda p: str(p))
def test_every_shipped_config_validates(cfg, capsys):
    code, so, se = run_cli(["validate", cfg], capsys)
    assert code == 0, se
    assert so.strip().startswith(f"{cfg}: ok")


def test_every_shipped_sweep_is_among_the_validated():
    assert any("sweeps" in p.parts for p in ALL_CONFIGS)


def test_schema_is_json(capsys):
    code, so, _ = run_cli(["schema"], capsys)
    assert code == 0
    sch = json.loads(so)
    assert "plant" in sch["properties"] and "controller" in sch["properties"]


BAD = [
    ("plant:\n  frictoin: {model: lugre}\n", "plant.frictoin", "unknown key"),
    ("plant:\n  M: -1\n", "plant.M", "greater than 0"),
    ("plant:\n  m: 0\n", "plant.m", "greater than 0"),
    ("plant:\n  M: heavy\n", "plant.M", "number"),
    ("plant:\n  friction: {model: exponential, F_s: 0.2}\n", "plant.friction", "F_s"),
    ("plant:\n  friction: {model: foo}\n", "plant.friction.model", "Input should be"),
    ("controller:\n  design: {model: augmented, smoothing: {sign: sigmoid, a: 0}}\n", "controller.design.smoothing.a", "greater than 0"),
    ("controller:\n  design: {smoothing: {eps: -1}}\n", "controller.design.smoothing.eps", "greater than 0"),
    ("simulation: {t_final: 0}\n", "simulation.t_final", "greater than 0"),
    ("simulation: {t_final: .nan}\n", "simulation.t_final", "finite"),
    ("controller: {Q: [1, -1, 1, 1]}\n", "controller", "positive semidefinite"),
    ("controller: {R: 0}\n", "controller", "positive"),
    ("controller: {kind: pid}\n", "controller", "kind"),
    ("plant:\n  friction: {model: coulomb}\ncontroller:\n  design: {model: augmented}\n", "controller.design.smoothing.sign", "sigmoid or dirac"),
]


@pytest.mark.parametrize("text,field,problem", BAD)
@pytest.mark.parametrize("cmd", ["validate", "run"])
def test_bad_config_one_line_exit_2(tmp_path, capsys, text, field, problem, cmd):
    p = write(tmp_path, text)
    out = tmp_path / "r.h5"
    args = [cmd, p] + (["-o", out] if cmd == "run" else [])
    code, so, se = run_cli(args, capsys)
    assert code == 2
    lines = se.strip().splitlines()
    assert len(lines) == 1, se
    assert str(p) in lines[0] and field in lines[0] and problem in lines[0], lines[0]
    assert "Traceback" not in se
    assert not out.exists()


def test_yaml_error_has_line_number(tmp_path, capsys):
    p = write(tmp_path, "plant:\n  M: 1\n  m: [1, 2\n")
    code, _, se = run_cli(["validate", p], capsys)
    assert code == 2 and f"{p}:" in se and "malformed YAML" in se
    assert se.count("\n") == 1


def test_field_error_reports_line(tmp_path, capsys):
    p = write(tmp_path, "name: x\nplant:\n  kind: cartpole\n  M: -3\n")
    code, _, se = run_cli(["validate", p], capsys)
    assert code == 2 and f"{p}:4:" in se


@pytest.mark.parametrize("text,problem", [("", "empty"), ("[1, 2]\n", "mapping"), ("just a string\n", "mapping")])
def test_not_a_mapping(tmp_path, capsys, text, problem):
    p = write(tmp_path, text)
    code, _, se = run_cli(["validate", p], capsys)
    assert code == 2 and problem in se and se.count("\n") == 1


@pytest.mark.parametrize("exc", ["NotBatchable", "DesignError", "ResultFileError", "Interrupted"])
def test_every_fricctl_error_is_one_line(exc, tmp_path, capsys, monkeypatch):
    """Any FricctlError a command raises ends as one line: exit 2, or 130 for an interrupt."""
    import fricctl.cli.run as run_cmd
    import fricctl.errors as errors

    def refuse(out, config):
        raise getattr(errors, exc)(f"{out}: refused for the test")

    monkeypatch.setattr(run_cmd, "check_output", refuse)
    code, so, se = run_cli(["run", "configs/paper/fig2_lqr_coulomb.yaml", "-o", tmp_path / "r.h5"], capsys)
    assert code == (130 if exc == "Interrupted" else 2)
    assert se.strip().splitlines() == [f"fricctl: {'' if exc == 'Interrupted' else 'error: '}{tmp_path / 'r.h5'}: "
                                       "refused for the test"]
    assert not (tmp_path / "r.h5").exists()


def test_missing_file(tmp_path, capsys):
    code, _, se = run_cli(["run", tmp_path / "nope.yaml"], capsys)
    assert code == 2 and "file not found" in se and "nope.yaml" in se


def test_set_override_and_bad_set(tmp_path, capsys):
    out = tmp_path / "r.h5"
    code, _, se = run_cli(["run", "configs/benchmarks/breakaway_block.yaml", "-o", out,
                           "--set", "controller.amplitude=0.9", "--set", "simulation.t_final=1"], capsys)
    assert code == 0, se
    with h5py.File(out) as f:
        assert f["timeseries/state"][-1, 0] > 0  # 0.9 N > F_s breaks it away
    code, _, se = run_cli(["validate", "configs/benchmarks/breakaway_block.yaml", "--set", "plant.mass=-2"], capsys)
    assert code == 2 and "plant.mass" in se
    code, _, se = run_cli(["validate", "configs/benchmarks/breakaway_block.yaml", "--set", "novalue"], capsys)
    assert code == 2 and "dotted.key=value" in se


def test_diverging_run_is_written_with_status(tmp_path, capsys):
    out = tmp_path / "r.h5"
    code, so, se = run_cli(["run", "configs/paper/fig1_lqr.yaml", "-o", out, "--set", "controller.u_max=0.3",
                            "--set", "plant.initial.theta=0.8"], capsys)
    assert code == 0, se
    with h5py.File(out) as f:
        assert bool(f["metrics"].attrs["stabilized"]) is False
        assert f["solver"].attrs["status"] == "diverged"


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda p: str(p))
def test_every_shipped_config_runs_short(cfg, tmp_path, capsys):
    """Every config runs end to end (horizon cut to 3 s here; full length: -m slow), and every number it
    stores (metrics, controller arrays and NOC coefficients, solver counters, sampled time series) equals the
    golden file (tests/golden/quick.json): to 1e-9 relative with the recorded library versions, at tolerances
    derived from each number's solver settings with other versions (benchmarks/golden.py: tolerance)."""
    out = tmp_path / "r.h5"
    code, so, se = run_cli(["run", cfg, "-o", out, "--set", "simulation.t_final=3"], capsys)
    assert code == 0, se
    with h5py.File(out) as f:
        assert f["solver"].attrs["status"] in ("success", "diverged", "hit_track_limit")
    key = "run/" + cfg.relative_to("configs").with_suffix("").as_posix()
    assert key in GOLDEN_QUICK, f"{key}: a new config; record it with benchmarks/golden.py record"
    diffs = GOLDEN.compare({key: GOLDEN_QUICK[key]}, {key: GOLDEN.extract(out)}, rtol=1e-9,
                           same_env=GOLDEN_SAME_ENV)
    assert not diffs, "\n".join(diffs[:20])


@pytest.mark.slow
@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda p: str(p))
def test_every_shipped_config_runs_full(cfg, tmp_path, capsys):
    code, so, se = run_cli(["run", cfg, "-o", tmp_path / "r.h5"], capsys)
    assert code == 0, se


def test_duplicate_key_is_refused_with_line(tmp_path, capsys):
    p = write(tmp_path, "controller: {kind: lqr}\nplant: {M: 1}\ncontroller: {kind: noc}\n")
    code, _, se = run_cli(["validate", p], capsys)
    assert code == 2 and f"{p}:3" in se and "duplicate key 'controller'" in se and "line 1" in se
    assert se.count("\n") == 1


@pytest.mark.parametrize("text, expect", [
    ("plant: {frictoin: {model: lugre}}\n", "plant.frictoin: unknown key (did you mean 'friction'?)"),
    ("compensator: {kind: aad, harmonic: 3}\n", "compensator.harmonic: unknown key (did you mean 'harmonics'?)"),
    ("simulaton: {t_final: 1}\n", "simulaton: unknown key (did you mean 'simulation'?)"),
    ("controller: {kind: nco}\n", "(did you mean 'noc'?)"),
    ("plant: {friction: {model: lugr}}\n", "(did you mean 'lugre'?)"),
    ("plant: {kind: block, mas: 1}\n", "plant.mas: unknown key (did you mean 'mass'?)"),
])
def test_misspelt_key_or_kind_gets_a_suggestion(tmp_path, capsys, text, expect):
    code, _, se = run_cli(["validate", write(tmp_path, text)], capsys)
    assert code == 2 and expect in se, se


def test_version(capsys):
    from fricctl import __version__

    code, so, _ = run_cli(["--version"], capsys)
    assert code == 0 and so.strip() == f"fricctl {__version__}"


@pytest.mark.parametrize("text, line, warning", [
    ("controller:\n  design: {model: viscous, smoothing: {sign: sigmoid}}\n", 2,
     "controller.design.smoothing: has no effect with design model viscous"),
    ("plant: {friction: {model: none}}\ncontroller:\n  design: {model: augmented}\n", 3,
     "controller.design.model: augmented with friction model none is the nominal design"),
    ("plant: {friction: {model: coulomb, sigma0: 5}}\n", 1,
     "plant.friction.sigma0: has no effect with friction model coulomb"),
    ("plant: {friction: {model: lugre}}\ncontroller:\n  design:\n    model: augmented\n"
     "    smoothing: {abs: sqrt, a: 5}\n", 5, "controller.design.smoothing.a: has no effect on the augmented lugre design"),
    ("name: x\ncompensator: {kind: aad, frequencies_hz: [1.0], harmonics: 2}\n", 2,
     "compensator.harmonics: has no effect: frequencies_hz skips the identification"),
])
def test_options_that_change_nothing_warn_and_strict_refuses_them(tmp_path, capsys, text, line, warning):
    """Each warning names the file and the line of the field (issue 24), the error of --strict too."""
    p = write(tmp_path, text)
    code, so, se = run_cli(["validate", p], capsys)
    assert code == 0 and f"fricctl: warning: {p}:{line}: {warning}" in se, se
    code, so, se = run_cli(["validate", p, "--strict"], capsys)
    assert code == 2 and se.startswith(f"fricctl: error: {p}:{line}: {warning}") and len(se.strip().splitlines()) == 1
    code, so, se = run_cli(["run", p, "--strict", "-o", tmp_path / "r.h5"], capsys)
    assert code == 2 and not (tmp_path / "r.h5").exists()


def test_a_warning_names_the_override_or_the_sweep_line_that_gives_the_field(tmp_path, capsys):
    p = write(tmp_path, "name: x\nplant:\n  friction:\n    model: viscous\n    F_c: 0.5\n")
    code, _, se = run_cli(["validate", p, "--set", "plant.friction.F_s=1"], capsys)
    assert code == 0
    assert f"fricctl: warning: {p}:5: plant.friction.F_c: has no effect with friction model viscous" in se, se
    assert f"fricctl: warning: {p}: --set plant.friction.F_s: has no effect with friction model viscous" in se, se
    sw = write(tmp_path, f"name: s\nbase: {p.name}\nset:\n  plant.friction.v_s: 0.1\naxes:\n"
                         "  plant.friction.F_s: [1.0, 2.0]\n", name="s.yaml")
    code, _, se = run_cli(["validate", sw], capsys)
    assert code == 0, se
    assert f"{sw}:4: plant.friction.v_s: has no effect" in se and f"{sw}:6: plant.friction.F_s: has no effect" in se
    assert f"{p.resolve()}:5: plant.friction.F_c: has no effect" in se, se
    code, _, se = run_cli(["sweep", p, "--axis", "plant.friction.sigma0=[1e4,1e5]", "--dry-run"], capsys)
    assert code == 0 and f"{p}: --axis plant.friction.sigma0: has no effect" in se, se


def test_shipped_configs_change_nothing_silently(capsys):
    for cfg in ALL_CONFIGS:
        code, _, se = run_cli(["validate", "--strict", cfg], capsys)
        assert code == 0 and "warning" not in se, (cfg, se)


def test_a_bad_override_is_blamed_on_the_set_not_the_file(capsys):
    code, so, se = run_cli(["run", "configs/lqr_lugre.yaml", "--set", "simulation.t_finl=5"], capsys)
    assert code == 2 and "--set simulation.t_finl: unknown key (did you mean 't_final'?)" in se
    code, so, se = run_cli(["validate", "configs/lqr_lugre.yaml"], capsys)
    assert code == 0


def test_a_key_of_another_kind_says_which_kind_has_it(tmp_path, capsys):
    p = write(tmp_path, "controller: {kind: lqr, order: 5}\n")
    code, so, se = run_cli(["validate", p], capsys)
    assert code == 2 and "controller.order: unknown key for kind 'lqr' (it is a field of kind 'noc')" in se
    assert len(se.strip().splitlines()) == 1
