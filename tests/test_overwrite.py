"""No silent overwrite (issue 24): an output holding another result is replaced only with --force.

A command may replace its own earlier result (same kind, same name); a run file is never replaced by a
sweep, nor one config's result by another's, nor a file fricctl did not write — one line, exit 2, the
file unchanged. The default output of a sweep (results/sweeps/<name>.h5) is not a run's.
"""

from __future__ import annotations

import yaml

import fricctl
from fricctl.errors import UserError

SHORT = {"plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
         "controller": {"kind": "lqr", "design": {"model": "viscous"}},
         "simulation": {"t_final": 0.3, "dt_save": 0.01}}

SWEEP_ARGS = ("--axis", "plant.initial.theta=[0.05,0.1]", "--engine", "scipy", "-j", "0", "-q")


def _cfg(tmp_path, name):
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, **SHORT}))
    return p


def _one_line_refusal(res, path, before: bytes, *words):
    assert res.rc == 2, (res.out, res.err)
    assert len(res.err.strip().splitlines()) == 1, res.err
    assert str(path) in res.err and "--force" in res.err
    for w in words:
        assert w in res.err, res.err
    assert path.read_bytes() == before  # nothing overwritten
    assert not list(path.parent.glob("*.lock")) and not list(path.parent.glob("*.tmp-*"))  # nothing left behind


def test_sweep_over_a_run_file_is_refused_and_force_replaces_it(tmp_path, cli):
    cfg, out = _cfg(tmp_path, "exp"), tmp_path / "exp.h5"
    assert cli("run", cfg, "-o", out, "-q").rc == 0
    before = out.read_bytes()
    _one_line_refusal(cli("sweep", cfg, "-o", out, *SWEEP_ARGS), out, before, "a run result")
    assert not (tmp_path / "exp.h5.journal").exists()
    assert cli("sweep", cfg, "-o", out, *SWEEP_ARGS, "--force").rc == 0
    assert fricctl.load(out).kind == "grid"


def test_run_over_a_sweep_or_another_configs_run_is_refused(tmp_path, cli):
    a, b, out = _cfg(tmp_path, "a"), _cfg(tmp_path, "b"), tmp_path / "r.h5"
    assert cli("run", a, "-o", out, "-q").rc == 0
    assert cli("run", a, "-o", out, "-q").rc == 0  # its own result: replaced (a rerun)
    before = out.read_bytes()
    _one_line_refusal(cli("run", b, "-o", out, "-q"), out, before, "another config", "'a'")
    assert cli("run", b, "-o", out, "-q", "--force").rc == 0
    assert fricctl.load(out).name == "b"

    sw = tmp_path / "s.h5"
    assert cli("sweep", a, "-o", sw, *SWEEP_ARGS).rc == 0
    assert cli("sweep", a, "-o", sw, *SWEEP_ARGS).rc == 0  # its own sweep: resumed
    before = sw.read_bytes()
    _one_line_refusal(cli("run", a, "-o", sw, "-q"), sw, before, "a sweep result")


def test_a_file_fricctl_did_not_write_is_not_replaced(tmp_path, cli):
    cfg = _cfg(tmp_path, "exp")
    for name, data in (("notes.txt", b"my measurements\n"), ("data.h5", None)):
        out = tmp_path / name
        if data is None:
            import h5py

            with h5py.File(out, "w") as f:
                f["x"] = [1.0, 2.0]
            data = out.read_bytes()
        else:
            out.write_bytes(data)
        _one_line_refusal(cli("run", cfg, "-o", out, "-q"), out, data, "not a fricctl result")
        _one_line_refusal(cli("sweep", cfg, "-o", out, *SWEEP_ARGS), out, data, "not a fricctl result")
    empty = tmp_path / "empty.h5"
    empty.touch()  # nothing to lose
    assert cli("run", cfg, "-o", empty, "-q").rc == 0


def test_default_sweep_output_is_not_the_runs(tmp_path, cli, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = _cfg(tmp_path, "exp")
    assert cli("run", cfg, "-q").out.strip() == "results/exp.h5"
    before = (tmp_path / "results/exp.h5").read_bytes()
    res = cli("sweep", cfg, *SWEEP_ARGS)
    assert res.rc == 0 and res.out.strip() == "results/sweeps/exp.h5"
    assert (tmp_path / "results/exp.h5").read_bytes() == before
    assert fricctl.load("results/exp.h5").name == "exp"


def test_api_refuses_like_the_cli(tmp_path):
    cfg, out = _cfg(tmp_path, "exp"), tmp_path / "x.h5"
    out.write_text("not a result\n")
    try:
        fricctl.run(cfg, output=out)
    except UserError as exc:
        assert "force=True" in str(exc) and "not a fricctl result" in str(exc)
    else:
        raise AssertionError("fricctl.run replaced a foreign file")
    r = fricctl.run(cfg, output=out, force=True)
    assert out.read_bytes()[:4] == b"\x89HDF"
    other = fricctl.run({"name": "other", **SHORT})
    try:
        other.save(out)
    except UserError as exc:
        assert "another config" in str(exc)
    else:
        raise AssertionError("Run.save replaced another config's run")
    assert other.save(out, force=True) == out and fricctl.load(out).name == "other"
    assert r.name == "exp"
    try:  # a sweep over that run file: refused the same way, in the API's words
        fricctl.sweep(cfg, out, axes=["plant.initial.theta=[0.05,0.1]"], engine="scipy", workers=0)
    except UserError as exc:
        assert "a run result" in str(exc) and "force=True" in str(exc) and "--force" not in str(exc)
    else:
        raise AssertionError("fricctl.sweep replaced a run file")
    assert fricctl.load(out).name == "other"


def test_identify_and_export_do_not_write_over_a_result_file(tmp_path, cli):
    cfg, out = _cfg(tmp_path, "exp"), tmp_path / "exp.h5"
    assert cli("run", cfg, "-o", out, "-q").rc == 0
    other = tmp_path / "other.h5"
    assert cli("run", _cfg(tmp_path, "other"), "-o", other, "-q").rc == 0
    before = other.read_bytes()
    res = cli("export", out, "-o", other)
    assert res.rc == 2 and "holds a run result ('other')" in res.err and len(res.err.strip().splitlines()) == 1
    assert other.read_bytes() == before
    from pathlib import Path

    data = Path(__file__).resolve().parent.parent / "examples" / "data" / "friction_map.csv"
    res = cli("identify", data, "-o", other)
    assert res.rc == 2 and "a FIT file is not written over it" in res.err and len(res.err.strip().splitlines()) == 1
    assert other.read_bytes() == before
    assert cli("export", out, "-o", tmp_path / "ctrl.json", "-q").rc == 0  # anything else: as before
    assert cli("identify", data, "-o", tmp_path / "fit.yaml", "-q").rc == 0


def test_export_and_identify_do_not_write_over_a_file_they_did_not_write(tmp_path, cli):
    """``export -o`` / ``identify -o`` onto a config or a CSV (found by benchmarks/hostile.py: both were
    replaced): one line, exit 2, the file unchanged; their own earlier output is replaced; --force replaces."""
    run = tmp_path / "r.h5"
    assert cli("run", "configs/lqr_lugre.yaml", "-o", run, "-q", "--set", "simulation.t_final=0.5").rc == 0
    cfg = tmp_path / "mine.yaml"
    cfg.write_text("plant: {kind: cartpole}\n")
    for fmt in ("json", "c", "mat"):
        r = cli("export", run, "--format", fmt, "-o", cfg, "-q")
        assert r.rc == 2 and "did not write" in r.err and r.err.strip().count("\n") == 0, r.err
        assert cfg.read_text() == "plant: {kind: cartpole}\n"
        own = tmp_path / f"k.{fmt}"
        assert cli("export", run, "--format", fmt, "-o", own, "-q").rc == 0
        assert cli("export", run, "--format", fmt, "-o", own, "-q").rc == 0, fmt  # its own earlier export
    assert cli("export", run, "-o", cfg, "-q", "--force").rc == 0 and '"fricctl-controller"' in cfg.read_text()
    data = tmp_path / "map.csv"
    data.write_text("v,F\n" + "".join(f"{v},{0.5 * (1 if v > 0 else -1) + 0.1 * v}\n" for v in (-2, -1, -0.5, 0.5, 1, 2)))
    other = tmp_path / "other.csv"
    other.write_text("keep me\n")
    r = cli("identify", data, "--model", "coulomb", "-o", other, "-q")
    assert r.rc == 2 and "did not write" in r.err and other.read_text() == "keep me\n", r.err
    fit = tmp_path / "f.yaml"
    assert cli("identify", data, "--model", "coulomb", "-o", fit, "-q").rc == 0
    assert cli("identify", data, "--model", "coulomb", "-o", fit, "-q").rc == 0
