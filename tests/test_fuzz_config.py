"""Config fuzzing (issue 7, part 1): generated configs through ``fricctl validate`` and ``fricctl run``.

Valid configs are generated from the config's own vocabulary; broken ones are a valid config with
exactly one thing wrong (a field of the wrong type, out of range, NaN/inf, a huge number, an unknown
key, a wrong ``kind``, a section that is not a mapping), given either in the file or through
``--set``, plus whole-file breakage (empty, not a mapping, malformed YAML, deep nesting, binary,
alias bombs). The property, as a user meets it:

* exit 0, or exit 2 with exactly one line on stderr, ``fricctl: error: <file>...: <field>: ...``,
  naming the file and the broken field — never a traceback;
* ``run`` leaves either a complete result file or nothing (no file under the final name and no
  ``*.tmp-*`` beside it).

Counts of what was tried are printed (``pytest -s``) for the reliability report.
"""

from __future__ import annotations

import copy
import math
import os
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

COUNTS: Counter = Counter()
#: FRICCTL_FUZZ_SCALE=10 multiplies every example budget (soak runs)
SCALE = float(os.environ.get("FRICCTL_FUZZ_SCALE", "1"))


def scaled(n: int) -> int:
    return max(1, int(n * SCALE))


FUZZ = settings(
    deadline=None,
    # the default run draws the same examples every time (CI must not pass or fail by luck);
    # FRICCTL_FUZZ_RANDOM=1 explores new ones (with FRICCTL_FUZZ_SCALE for soak runs)
    derandomize=os.environ.get("FRICCTL_FUZZ_RANDOM", "0") != "1",
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)


@pytest.fixture(scope="module", autouse=True)
def _report_counts():
    yield
    if COUNTS:
        print("\n[fuzz counts] " + ", ".join(f"{k}={v}" for k, v in sorted(COUNTS.items())))


# ------------------------------------------------------------------------------ valid configs

FRICTION_MODELS = ["none", "viscous", "coulomb", "davinci", "exponential", "stribeck", "lugre"]
fin = dict(allow_nan=False, allow_infinity=False)


@st.composite
def friction(draw):
    model = draw(st.sampled_from(FRICTION_MODELS))
    F_c = draw(st.floats(0.05, 1.0, **fin))
    out = {"model": model}
    if draw(st.booleans()):
        out.update(F_c=F_c, F_s=F_c + draw(st.floats(0.0, 0.6, **fin)), v_s=draw(st.floats(0.01, 0.5, **fin)),
                   F_v=draw(st.floats(0.0, 5.0, **fin)))
    if model == "lugre" and draw(st.booleans()):
        out.update(sigma0=draw(st.floats(20.0, 500.0, **fin)), sigma1=draw(st.floats(0.0, 80.0, **fin)))
    return out


@st.composite
def feedback(draw, fm: str):
    kind = draw(st.sampled_from(["lqr", "lqr", "noc"]))
    design_model = draw(st.sampled_from(["nominal", "viscous", "augmented"]))
    design: dict = {"model": design_model}
    if design_model == "augmented":
        design["smoothing"] = {"sign": draw(st.sampled_from(["sigmoid", "dirac"])),
                               "a": draw(st.sampled_from([20.0, 100.0])) , "abs": "sqrt", "eps": 1e-3}
        if design["smoothing"]["sign"] == "dirac":
            design["smoothing"]["a"] = draw(st.sampled_from([0.01, 0.05]))
        if fm == "lugre":
            design["z_source"] = draw(st.sampled_from(["oracle", "observer"]))
    if draw(st.booleans()):
        design["nominal"] = {"m": draw(st.floats(0.15, 0.35, **fin))}
    c = {"kind": kind, "design": design}
    if kind == "noc":
        c["order"] = draw(st.integers(1, 3))
    if draw(st.booleans()):
        c["Q"] = [draw(st.floats(0.1, 100.0, **fin)) for _ in range(4)]
        c["R"] = draw(st.floats(0.1, 10.0, **fin))
    if draw(st.booleans()):
        c["u_max"] = draw(st.floats(1.0, 50.0, **fin))
    return c


@st.composite
def valid_config(draw) -> dict:
    fm = friction()
    if draw(st.integers(0, 4)) == 0:  # block plant, open-loop force
        plant = {"kind": "block", "mass": draw(st.floats(0.2, 3.0, **fin)), "friction": draw(fm),
                 "spring_k": draw(st.sampled_from([0.0, 2.0])), "spring_velocity": draw(st.sampled_from([0.0, 0.1]))}
        controller = draw(st.sampled_from([
            {"kind": "none"},
            {"kind": "open_loop", "signal": "sine", "amplitude": 2.0, "frequency_hz": 1.0},
            {"kind": "open_loop", "signal": "ramp", "rate": 5.0},
        ]))
        compensator = {"kind": "none"}
    else:
        fr = draw(fm)
        plant = {"kind": "cartpole", "friction": fr, "initial": {"theta": draw(st.floats(-0.3, 0.3, **fin))}}
        if draw(st.booleans()):
            plant.update(M=draw(st.floats(0.3, 2.0, **fin)), m=draw(st.floats(0.1, 0.5, **fin)),
                         l=draw(st.floats(0.15, 0.5, **fin)))
        controller = draw(st.one_of(feedback(fr["model"]), st.just({"kind": "none"})))
        compensator = {"kind": "none"}
        if controller["kind"] in ("lqr", "noc") and draw(st.integers(0, 5)) == 0:
            compensator = {"kind": "aad", "frequencies_hz": [draw(st.floats(0.5, 5.0, **fin))]}
        if draw(st.booleans()):
            del plant["kind"]  # the default kind (cartpole) applies
    return {
        "name": draw(st.sampled_from(["fuzz", "fuzz-1", "fuzz run (α)"])),
        "plant": plant,
        "controller": controller,
        "compensator": compensator,
        "simulation": {"t_final": draw(st.sampled_from([0.05, 0.1, 0.2])), "dt_save": 0.01, "max_wall_time": 5.0},
    }


# ------------------------------------------------------------------------------ one broken field

def leaves(d: dict, prefix=()):
    """(path, value) of every non-mapping entry, mapping paths too (for unknown keys)."""
    for k, v in d.items():
        p = prefix + (k,)
        if isinstance(v, dict):
            yield from leaves(v, p)
        else:
            yield p, v


def mappings(d: dict, prefix=()):
    yield prefix
    for k, v in d.items():
        if isinstance(v, dict) and k != "nominal":
            yield from mappings(v, prefix + (k,))


def set_path(d: dict, path, value) -> dict:
    d = copy.deepcopy(d)
    cur = d
    for k in path[:-1]:
        cur = cur[k]
    cur[path[-1]] = value
    return d


STRING_FIELDS = {"name", "description"}
#: always invalid for every non-string leaf
BAD_ALWAYS = [("string", "not-a-number"), ("nan", math.nan), ("inf", math.inf), ("-inf", -math.inf),
              ("mapping", {"x": 1}), ("bigint", 10**400)]
#: invalid for most leaves; a few fields accept them (p_ref may be huge, theta may be negative, ...)
BAD_MAYBE = [("negative", -1.0), ("zero", 0), ("huge", 1e300), ("tiny", 1e-300), ("-huge", -1e300),
             ("list", [1, 2, 3]), ("bool", True), ("null", None), ("nested", [[[[1]]]])]
#: keys a user might mistype; includes words that are also kind tags
UNKNOWN_KEYS = ["t_finall", "Fc", "kind_", "gain", "none", "lqr", "block", "aad", "cartpole", "Q_", "1", "é"]


@st.composite
def broken_config(draw):
    """(config mapping, what broke, path named in the message, must_fail)."""
    base = draw(valid_config())
    how = draw(st.sampled_from(["leaf_always", "leaf_maybe", "unknown_key", "kind", "section"]))
    if how in ("leaf_always", "leaf_maybe"):
        paths = [(p, v) for p, v in leaves(base) if p[-1] not in STRING_FIELDS and p[-1] != "kind"]
        path, _ = draw(st.sampled_from(paths))
        label, bad = draw(st.sampled_from(BAD_ALWAYS if how == "leaf_always" else BAD_MAYBE))
        return set_path(base, path, bad), f"{how}:{label}", path, how == "leaf_always"
    if how == "unknown_key":
        where = draw(st.sampled_from(list(mappings(base))))
        key = draw(st.one_of(st.sampled_from(UNKNOWN_KEYS),
                             st.text(st.characters(whitelist_categories=("Ll", "Lu", "Nd")), min_size=1, max_size=8)))
        cur = base
        for k in where:
            cur = cur[k]
        if key in cur:
            key = key + "_x"
        return set_path(base, where + (key,), 1.0), "unknown_key", where + (key,), True
    if how == "kind":
        sec = draw(st.sampled_from(["plant", "controller", "compensator"]))
        bad = draw(st.sampled_from(["rocket", "LQR", "", 3, None, [1], "cartpol"]))
        return set_path(base, (sec, "kind"), bad), f"kind:{bad!r}", (sec,), True
    sec = draw(st.sampled_from(["plant", "controller", "compensator", "simulation", "metrics", "plant.friction"]))
    path = tuple(sec.split("."))
    if path == ("plant", "friction") and "friction" not in base["plant"]:
        path = ("simulation",)
    bad = draw(st.sampled_from([3, "x", [1, 2], True]))
    return set_path(base, path, bad), "section", path, True


# ------------------------------------------------------------------------------ checks


def assert_one_line_error(res, cfg_path: Path, must_name: tuple = ()):
    assert res.rc == 2, (res.rc, res.out[-500:], res.err[-2000:])
    assert "Traceback" not in res.err and "Traceback" not in res.out
    # "has no effect" warnings of the validation may precede the error; the error itself is one line
    lines = [ln for ln in res.err.strip().splitlines() if not ln.startswith("fricctl: warning: ")]
    assert len(lines) == 1, res.err
    msg = lines[0]
    assert msg.startswith("fricctl: error: "), msg
    assert str(cfg_path) in msg, f"message does not name the file: {msg}"
    for part in must_name:
        assert part in msg, f"message does not name {part!r}: {msg}"
    return msg


def assert_nothing_written(out: Path):
    assert not out.exists(), f"{out} written although the command failed"
    stray = [p.name for p in out.parent.iterdir() if ".tmp-" in p.name]
    assert not stray, f"temporary files left: {stray}"


def dotted(path) -> str:
    return ".".join(str(p) for p in path)


def _write(tmp: Path, data) -> Path:
    p = tmp / "cfg.yaml"
    p.write_text(yaml.safe_dump(data, allow_unicode=True, sort_keys=False), encoding="utf-8")
    return p


def _fresh(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fz")


# ------------------------------------------------------------------------------ tests


@settings(FUZZ, max_examples=scaled(40))
@given(cfg=valid_config())
def test_valid_configs_validate_and_run(cfg, tmp_path_factory, cli, complete_run):
    d = _fresh(tmp_path_factory)
    p = _write(d, cfg)
    res = cli("validate", p)
    assert res.rc == 0, res.err
    # a generated config may set options its models ignore: those are warnings, one line each, nothing else
    assert all(ln.startswith(f"fricctl: warning: {p}:") and ("has no effect" in ln or " is the " in ln)
               for ln in res.err.splitlines()), res.err
    out = d / "out.h5"
    res = cli("run", p, "-o", out, "-q")
    COUNTS["valid"] += 1
    assert "Traceback" not in res.err
    if res.rc == 0:
        info = complete_run(out)
        COUNTS[f"valid_run_{info['solver']['status']}"] += 1
        assert res.out.strip() == str(out)
    else:  # a design that cannot be done is a user error, one line
        assert_one_line_error(res, p, ("controller",))
        assert_nothing_written(out)
        COUNTS["valid_run_design_error"] += 1
    assert not [q for q in d.iterdir() if ".tmp-" in q.name]


@settings(FUZZ, max_examples=scaled(250))
@given(case=broken_config(), via_set=st.booleans())
def test_one_broken_field_validate(case, via_set, tmp_path_factory, cli):
    data, what, path, must_fail = case
    d = _fresh(tmp_path_factory)
    if via_set and what.startswith("leaf") and not isinstance(_leaf(data, path), dict):
        # the same break given on the command line: --set dotted.path=<yaml>
        good = set_path(data, path, 1.0)
        p = _write(d, good)
        value = yaml.safe_dump(_leaf(data, path), default_flow_style=True).strip().removesuffix("...").strip()
        args = ["--set", f"{dotted(path)}={value}"]
        what = "set:" + what
    else:
        p = _write(d, data)
        args = []
    res = cli("validate", p, *args)
    COUNTS["broken_tried"] += 1
    COUNTS["broken_" + what.split(":")[0] if not what.startswith("set:") else "broken_via_set"] += 1
    assert "Traceback" not in res.err
    if res.rc == 0:
        assert not must_fail, f"{what} at {dotted(path)} was accepted"
        COUNTS["broken_maybe_accepted"] += 1
        return
    COUNTS["broken_refused"] += 1
    if must_fail:
        msg = assert_one_line_error(res, p, (dotted(path),) if path else ())
    else:  # a value refused by a cross-field check names the section and the field
        msg = assert_one_line_error(res, p, (dotted(path[:-1]),) if len(path) > 1 else ())
        assert str(path[-1]) in msg, msg


def _leaf(data, path):
    cur = data
    for k in path:
        cur = cur[k]
    return cur


@settings(FUZZ, max_examples=scaled(30))
@given(case=broken_config())
def test_one_broken_field_run_writes_nothing_or_complete(case, tmp_path_factory, cli, complete_run):
    data, what, path, must_fail = case
    d = _fresh(tmp_path_factory)
    p = _write(d, data)
    out = d / "res" / "out.h5"
    args = [] if "max_wall_time" in path else ["--set", "simulation.max_wall_time=3"]
    res = cli("run", p, "-o", out, "-q", *args)
    COUNTS["broken_run"] += 1
    assert "Traceback" not in res.err
    if res.rc == 0:
        assert not must_fail, f"{what} at {dotted(path)} ran"
        complete_run(out)
    else:
        assert_one_line_error(res, p)
        if out.parent.exists():
            assert_nothing_written(out)


# ------------------------------------------------------------------------------ whole-file breakage


def _deep_list(n):
    return "Q: " + "[" * n + "]" * n


def _deep_map(n):
    return "a: " + "{a: " * n + "1" + "}" * n


def _alias_bomb(levels=9):
    lines = ["a0: &a0 [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    return lines


WHOLE_FILE = {
    "empty": b"",
    "blank": b"   \n\n",
    "comment_only": b"# nothing here\n",
    "null": b"null\n",
    "list": b"- 1\n- 2\n",
    "scalar": b"42\n",
    "string": b'"a string"\n',
    "unclosed_flow": b"plant: {kind: cartpole\n",
    "unclosed_list": b"controller: {Q: [1, 2\n",
    "bad_indent": b"plant:\n  kind: cartpole\n friction: 3\n",
    "mapping_value": b"a: b: c\n",
    "tab": b"plant:\n\tkind: cartpole\n",
    "unknown_tag": b"plant: !!python/object:os.system {}\n",
    "binary": bytes(range(256)),
    "nul": b"name: a\x00b\n",
    "latin1": "name: caf\xe9\n".encode("latin-1"),
    "bom_ok": "\ufeffname: bom\n".encode("utf-8"),
    "deep_list": _deep_list(5000).encode(),
    "deep_map": _deep_map(3000).encode(),
    "deep_list_ok_yaml": _deep_list(60).encode(),
    "alias_bomb_Q": ("\n".join(_alias_bomb()) + "\ncontroller: {kind: lqr, Q: *a8}\n").encode(),
    "alias_bomb_gamma": ("\n".join(_alias_bomb()) + "\ncompensator: {kind: aad, gamma: *a8}\n").encode(),
    "alias_bomb_name": ("\n".join(_alias_bomb()) + "\nname: *a8\n").encode(),
    "huge_float_literal": b"simulation: {t_final: 1.0e400}\n",
    "huge_int_literal": b"simulation: {t_final: 1" + b"0" * 500 + b"}\n",
    "exp_without_dot": b"simulation: {t_final: 1e3}\n",  # YAML 1.1: a string
    "nan_literal": b"plant: {M: .nan}\n",
    "dup_section_not_map": b"plant: 3\n",
    "key_is_list": b"? [a, b]\n: 1\n",
    "key_is_int": b"1: 2\n",
    "key_is_null": b"~: 2\n",
    "many_docs": b"name: a\n---\nname: b\n",
    "long_line": b"name: " + b"x" * 200000 + b"\n",
}


@pytest.mark.parametrize("case", sorted(WHOLE_FILE))
@pytest.mark.parametrize("cmd", ["validate", "run"])
def test_whole_file_breakage(case, cmd, tmp_path, cli, complete_run):
    p = tmp_path / f"{case}.yaml"
    p.write_bytes(WHOLE_FILE[case])
    out = tmp_path / "out" / "r.h5"
    args = []
    if cmd == "run":  # keep the horizon short unless the case is about t_final itself
        short = (["simulation.max_wall_time=1", "simulation.dt_save=0.5"] if b"t_final" in WHOLE_FILE[case]
                 else ["simulation.t_final=0.05"])
        args = ["-o", out, "-q", *[a for s in short for a in ("--set", s)]]
    res = cli(cmd, p, *args)
    COUNTS["whole_file_" + cmd] += 1
    assert "Traceback" not in res.err
    if res.rc == 0:
        # only a few of these are legal configs: a long name, a BOM, "1e3" (a YAML string pydantic reads as 1000)
        assert case in ("bom_ok", "long_line", "exp_without_dot"), (case, res.out)
        if cmd == "run":
            complete_run(out)
        return
    assert_one_line_error(res, p)
    assert not out.exists()
    if out.parent.exists():
        assert_nothing_written(out)


@pytest.mark.parametrize("case", ["alias_bomb_Q", "alias_bomb_gamma", "deep_list"])
def test_pathological_yaml_is_refused_quickly(case, tmp_path, cli):
    import time

    p = tmp_path / "c.yaml"
    p.write_bytes(WHOLE_FILE[case])
    t0 = time.perf_counter()
    res = cli("validate", p)
    assert res.rc == 2
    assert time.perf_counter() - t0 < 10.0  # a 10⁹-entry alias bomb, never expanded


@settings(FUZZ, max_examples=scaled(80))
@given(text=st.text(st.characters(blacklist_categories=("Cs",)), max_size=200))
def test_arbitrary_text(text, tmp_path_factory, cli):
    d = _fresh(tmp_path_factory)
    p = d / "t.yaml"
    p.write_text(text, encoding="utf-8")
    res = cli("validate", p)
    COUNTS["arbitrary_text"] += 1
    assert "Traceback" not in res.err
    if res.rc != 0:
        assert_one_line_error(res, p)


# ------------------------------------------------------------------------------ arguments of every command


def _commands():
    from fricctl.cli import _register_optional, app

    _register_optional()
    return {c.name or c.callback.__name__ for c in app.registered_commands}


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["run"], "Missing argument"),
        (["run", "{missing}"], "file not found"),
        (["run", "{dir}"], "is a directory"),
        (["run", "{ok}", "--bogus"], "No such option"),
        (["run", "{ok}", "--set"], "requires an argument"),
        (["run", "{ok}", "--set", "noequals"], "expected dotted.key=value"),
        (["run", "{ok}", "--set", "=1"], "empty key"),
        (["run", "{ok}", "--set", "a..b=1"], "empty key"),
        (["run", "{ok}", "--set", "simulation=3", "--set", "simulation.t_final=1"], "not a mapping"),
        (["run", "{ok}", "--set", "plant.M=abc"], "plant.M"),
        (["validate", "{ok}", "--set", "controller.Q={deep}"], "nested too deeply"),
        (["run", "{ok}", "--set", "plant.M=.nan"], "plant.M"),
        (["run", "{ok}", "--set", "simulation.t_final=-1"], "simulation.t_final"),
        (["run", "{ok}", "-o", "{dir}"], "is a directory"),
        (["run", "{ok}", "-o", "{file}/x.h5"], "not a folder"),
        (["run", "{ok}", "-o", "{ok}"], "is the config file itself"),
        (["validate"], "Missing argument"),
        (["validate", "{missing}"], "file not found"),
        (["validate", "/dev/zero"], "too large for a config file"),
        (["run", "/dev/zero"], "too large for a config file"),
        (["validate", "{ok}", "--set", "plant.friction.model=rubber"], "plant.friction.model"),
        (["schema", "extra"], "unexpected extra argument"),
        (["nosuchcommand"], "No such command"),
        (["report", "{missing}"], "{missing}"),
        (["report", "{empty_dir}"], "no readable"),
        (["report", "{ok}"], "{ok}"),
        (["report", "{ok_h5}", "-o", "{file}"], "{file}"),
        (["reproduce", "--configs", "{missing}"], "not found"),
        (["reproduce", "--configs", "{cfgdir}", "--only", "("], "invalid regex"),
        (["sweep", "{missing}"], "{missing}"),
        (["sweep", "{dir}"], "{dir}"),
        (["sweep", "{ok}", "--axis", "nonsense"], "expected dotted.field=values"),
        (["sweep", "{ok}", "--axis", "plant.M=linspace(1,2)"], "plant.M"),
        (["sweep", "{ok}", "--axis", "plant.M=linspace(a,b,3)"], "plant.M"),
        (["sweep", "{ok}", "--axis", "plant.M=[]"], "plant.M"),
        (["sweep", "{ok}", "--axis", "plant.M=[-1,2]"], "plant.M"),
        (["sweep", "{ok}", "--axis", "plant.nope=[1,2]"], "plant.nope"),
        (["sweep", "{ok}", "--axis", "plant.M=logspace(0,400,3)"], "plant.M"),
        (["sweep", "{ok}", "--engine", "foo"], "--engine"),
        (["sweep", "{ok}", "--chunk", "0"], "--chunk"),
        (["sweep", "{ok}", "--zip", "a,b"], "zip"),
        (["sweep", "{ok}", "--convergence", "plant.M:med"], "--convergence"),
        (["sweep", "{ok}", "--doa", ","], "study"),
        (["sweep", "{ok}", "--set", "plant.M=abc"], "plant.M"),
        (["sweep", "{ok}", "--workers", "x"], "--workers"),
    ],
)
def test_command_arguments_one_line(argv, expect, tmp_path, cli):
    cmd = argv[0]
    known = _commands()
    if cmd != "nosuchcommand" and cmd not in known:
        pytest.skip(f"fricctl {cmd} not available yet")
    ok = tmp_path / "ok.yaml"
    ok.write_text("name: ok\nsimulation: {t_final: 0.05}\n")
    (tmp_path / "dir").mkdir()
    (tmp_path / "empty_dir").mkdir()
    (tmp_path / "cfgdir" / "paper").mkdir(parents=True)
    (tmp_path / "cfgdir" / "paper" / "a.yaml").write_text("name: a\n")
    (tmp_path / "file").write_text("x")
    ok_h5 = tmp_path / "ok.h5"
    if "{ok_h5}" in argv:
        assert cli("run", ok, "-o", ok_h5, "-q").rc == 0
    subs = {"{missing}": str(tmp_path / "missing.yaml"), "{dir}": str(tmp_path / "dir"), "{ok}": str(ok),
            "{file}": str(tmp_path / "file"), "{empty_dir}": str(tmp_path / "empty_dir"),
            "{cfgdir}": str(tmp_path / "cfgdir"), "{ok_h5}": str(ok_h5), "{deep}": "[" * 3000 + "]" * 3000}

    def sub(s):
        for k, v in subs.items():
            s = s.replace(k, v)
        return s

    before = set(os.listdir(tmp_path))
    res = cli(*[sub(a) for a in argv])
    assert res.rc == 2, (res.rc, res.out[-300:], res.err[-1500:])
    assert "Traceback" not in res.err
    lines = [ln for ln in res.err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, res.err
    assert sub(expect) in lines[0], lines[0]
    assert lines[0].startswith("fricctl: error: "), lines[0]
    created = set(os.listdir(tmp_path)) - before
    assert not [c for c in created if c.endswith(".h5") or ".tmp-" in c], created
