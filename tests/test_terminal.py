"""What a user reads in the terminal (issue 24): help shows flags as flags, lines fit the width."""

from __future__ import annotations

import re

import pytest

COMMANDS = ("run", "validate", "schema", "sweep", "report", "reproduce", "identify", "export")


def test_the_top_help_shows_flags_as_flags(cli):
    res = cli("--help")
    assert res.rc == 0 and "<bool>" not in res.out and "--version  print the version" in res.out


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_flags_as_flags(command, cli, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    res = cli(command, "--help")
    assert res.rc == 0, res.err
    text = res.out
    assert "<bool>" not in text, text
    options = text.split("Options:", 1)[1]
    assert "list[" not in options, options  # repeatable options name their value (KEY=VALUE, FILE)
    assert "--help" in text
    for line in text.splitlines():
        assert len(line) <= 100, line
    # a bare flag is listed without a value placeholder
    flags = {"run": "--force", "sweep": "--dry-run", "validate": "--strict", "reproduce": "--quick",
             "schema": "--markdown"}
    if command in flags:
        line = next(ln for ln in text.splitlines() if flags[command] in ln.split())
        assert not re.search(re.escape(flags[command]) + r"\s+<", line), line


# --------------------------------------------------------------------------------------------
# widths: fricctl.term, and what run, report, identify and reproduce print
# --------------------------------------------------------------------------------------------

LONG = ("lugre_aad: after_lc_amplitude 0.00436 m vs before_lc_amplitude 0.177 m (after/before 0.0247), "
        "stabilised True; for information, steady-state error before -0.00159 m, after 0.313 m")


def _widest(text: str) -> int:
    return max((len(line) for line in text.splitlines()), default=0)


def _words(text: str) -> list:
    return sorted(w for w in text.replace("-", " ").split() if set(w) != {"-"})


def test_width_is_100_off_a_terminal_and_columns_when_set(monkeypatch):
    from fricctl import term

    monkeypatch.delenv("COLUMNS", raising=False)
    assert term.width() == 100  # pytest captures stdout: not a terminal
    monkeypatch.setenv("COLUMNS", "73")
    assert term.width() == 73


@pytest.mark.parametrize("limit", [40, 60, 100])
def test_a_wide_table_fits_and_keeps_every_word(limit):
    from fricctl.term import table

    headers = ["claim", "verdict", "deciding numbers"] + [f"metric {i} [m² s]" for i in range(8)]
    rows = [[k, "supported (but the cart ends 0.313 m off the reference)", LONG] + [f"{i * 1.2345:.4g}"
                                                                                   for i in range(8)]
            for k in "abcde"]
    text = table(headers, rows, limit=limit)
    assert _widest(text) <= limit, text
    assert _words(text.replace("\n\n", "\n")).count("a") >= 1
    for cell in rows[0][1:3] + headers:  # nothing cut: every word of every cell is still there
        for word in cell.split():
            assert word in text, (word, text)
    # a table that fits is left as it is
    small = table(["a", "b"], [["1", "2"]], limit=limit)
    assert small.splitlines() == ["a  b", "-  -", "1  2"]


def test_a_one_row_table_too_wide_is_printed_one_column_per_line():
    from fricctl.term import table

    headers = ["run"] + [f"column number {i}" for i in range(12)]
    text = table(headers, [["lugre_aad"] + [str(i) for i in range(12)]], limit=60)
    lines = text.splitlines()
    assert _widest(text) <= 60 and lines[0].split() == ["run", "lugre_aad"]
    assert len(lines) == 2 + 12 and lines[-1].split() == ["column", "number", "11", "11"]


def test_wrap_indents_continuations_and_keeps_short_lines():
    from fricctl.term import wrap

    assert wrap("short line", 40) == "short line"
    out = wrap("  " + LONG, 50)
    assert _widest(out) <= 50 and all(ln.startswith("    ") for ln in out.splitlines()[1:])
    assert out.split() == LONG.split()
    # continuing a line already holding 30 characters (echo(..., nl=False))
    out = wrap(" success, stabilized=True, ise_p=0.2372, lc=0.0254 m [1.2 s; elapsed 3 s, ETA 1 min]", 60, start=30)
    first, *rest = out.splitlines()
    assert 30 + len(first) <= 60 and all(len(ln) <= 60 for ln in rest)


def _cfg(tmp_path, name, **plant):
    import yaml

    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump({"name": name, "plant": {"kind": "cartpole", "friction": {"model": "none"},
                                                         "initial": {"theta": 0.5232}, **plant},
                                 "controller": {"kind": name.split("_")[1], "design": {"model": "nominal"},
                                                **({"order": 3} if name.endswith("noc") else {})},
                                 "simulation": {"t_final": 1.0}}))
    return p


def test_run_and_report_fit_100_columns_and_claims_show_only_decided(tmp_path, cli, monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    monkeypatch.chdir(tmp_path)
    files = []
    for name in ("fig1_lqr", "fig1_noc"):
        res = cli("run", _cfg(tmp_path, name), "-o", f"{name}.h5")
        assert res.rc == 0, res.err
        assert _widest(res.out) <= 100, res.out
        files.append(f"{name}.h5")
    res = cli("report", *files, "-o", "rep")
    assert res.rc == 0, res.err
    assert _widest(res.out) <= 100, res.out
    # the inputs decide claim (a) only: its row, and one line naming the others
    claims = res.out.split("Claims of the seed", 1)[1].split("Summary: runs", 1)[0]
    assert "not evaluated" not in claims, claims
    assert claims.count("\na ") == 1 and "claims (b), (c), (d), (e)" in claims
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "not evaluated" not in md.split("## Summary of runs")[0]
    assert (tmp_path / "rep" / "claims.csv").read_text().count("not evaluated (missing") == 4
    # one run, no claim decided: no claims table at all
    res = cli("report", files[0], "-o", "rep1")
    assert res.rc == 0 and "Claims of the seed" not in res.out and _widest(res.out) <= 100


def test_the_smoothing_parameter_a_has_its_unit_in_schema_axes_and_readme(cli):
    import json
    from pathlib import Path

    from fricctl.analysis import registry

    schema = json.loads(cli("schema").out)
    unit = schema["$defs"]["SmoothingConfig"]["properties"]["a"]["unit"]
    assert "s/m" in unit and "m/s" in unit
    for key in ("controller.design.smoothing.a", "plant.friction.smooth_plant.a"):
        lab = registry.field_label(key)  # the axis of the sigmoid_a / dirac_a convergence figures
        assert "s/m" in lab and "m/s" in lab, lab
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert "(sigmoid, a in s/m)" in readme and "a in m/s" in readme


def test_reproduce_fits_100_columns(tmp_path, cli, monkeypatch):
    import yaml

    monkeypatch.delenv("COLUMNS", raising=False)
    paper = tmp_path / "configs" / "paper"
    paper.mkdir(parents=True)
    for name, fric in (("fig1_lqr", "none"), ("fig2_lqr_coulomb", "coulomb")):
        (paper / f"{name}.yaml").write_text(yaml.safe_dump(
            {"name": name, "plant": {"kind": "cartpole", "friction": {"model": fric}, "initial": {"theta": 0.2}},
             "controller": {"kind": "lqr", "design": {"model": "nominal" if fric == "none" else "viscous"}},
             "simulation": {"t_final": 1.0}}))
    (paper / "fig3_broken.yaml").write_text("plant: {kind: cartpole, mass_typo: 1}\n")
    res = cli("reproduce", "--configs", tmp_path / "configs", "-o", tmp_path / "out", "--quick")
    assert res.rc == 0, res.err
    assert "Claims of the seed" in res.out and "not evaluated" in res.out  # reproduce shows every claim
    assert max(len(line) for line in res.out.splitlines()) <= 100, res.out


def test_validate_fits_100_columns_on_every_shipped_config(cli, monkeypatch):
    from pathlib import Path

    monkeypatch.delenv("COLUMNS", raising=False)
    root = Path(__file__).resolve().parent.parent
    monkeypatch.chdir(root)
    for cfg in sorted(Path("configs").rglob("*.yaml")):
        res = cli("validate", cfg)
        assert res.rc == 0, res.err
        assert max(len(line) for line in res.out.splitlines()) <= 100, res.out
