"""docs/workflow.md, run: every ``fricctl`` command of its first bash block, in its order, on small settings.

The commands are read from the page itself (so the page cannot drift from what runs); each gets the small
settings of :data:`SMALL` (its own flags' values replaced, others added): 20 bootstrap replicates instead of
200, 3 friction samples of 3 s and three candidates instead of 200 samples of 10 s and the default set (and
the limit-cycle bound loosened to 0.1 m: a 3 s run has not settled).
Then the chain's results are checked as a user would read them: the fit covers the simulated contact's true
levels, the tuning file holds the ranking and the chosen design, the exported C header closes the sampled
loop within 1e-9 (or says that no compiler was found), the report exists.
"""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import h5py
import pytest
import yaml

from fricctl.export.ccompile import find_compiler
from tests.conftest import invoke

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "workflow.md"
CANDIDATES = [{"name": "lqr", "controller": {"kind": "lqr"}},
              {"name": "lqr+ff", "controller": {"kind": "lqr"}, "compensator": {"kind": "model_feedforward"}},
              {"name": "lqr+observer", "controller": {"kind": "lqr"}, "compensator": {"kind": "lugre_observer"}}]
SMALL = {"identify": [("--bootstrap", "20")],
         # the first --constraint (the limit cycle's) loosened: a 3 s run has not settled to a 2 cm cycle yet
         "tune": [("-n", "3"), ("--t-final", "3"), ("-j", "1"), ("--candidates", "cands.yaml"), ("-q", None),
                  ("--constraint", "lc_amplitude:p90<=0.1")],
         "export": [], "report": []}
TRUE = {"F_c": 0.431, "F_s": 0.844, "v_s": 0.105, "F_v": 3.0}  # examples/data/make_examples.py


def doc_commands() -> list[list[str]]:
    """The ``fricctl`` lines of the page's first bash block, as argument lists (without ``fricctl``)."""
    block = re.search(r"```bash\n(.*?)```", DOC.read_text(), re.S).group(1)
    return [shlex.split(line)[1:] for line in block.splitlines() if line.startswith("fricctl ")]


def small(argv: list[str]) -> list[str]:
    out = list(argv)
    for flag, value in SMALL[argv[0]]:
        if flag in out:
            if value is not None:
                out[out.index(flag) + 1] = value
        else:
            out += [flag] if value is None else [flag, value]
    return out


def test_the_page_lists_the_whole_chain():
    cmds = [c[0] for c in doc_commands()]
    assert cmds == ["identify", "tune", "export", "report"]


@pytest.fixture(scope="module")
def chain(tmp_path_factory, monkeypatch_module):
    d = tmp_path_factory.mktemp("workflow")
    (d / "examples").symlink_to(ROOT / "examples")
    (d / "cands.yaml").write_text(yaml.safe_dump(CANDIDATES, sort_keys=False))
    monkeypatch_module.chdir(d)
    results = []
    for argv in doc_commands():
        r = invoke(*small(argv))
        results.append((argv[0], r))
        assert r.rc in ((0, 1) if argv[0] == "export" else (0,)), (argv, r.err, r.out)
    return d, dict(results)


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_the_chain_as_a_user_reads_it(chain):
    """One test over the chain's results (one run of the chain per process: the fixture is per module and
    xdist would run it again in every worker that takes a test of this file)."""
    _fit_covers_the_true_contact(chain)
    _tune_ranks_the_candidates_and_writes_the_chosen_design(chain)
    _the_exported_header_closes_the_loop_or_says_why_not(chain)
    _the_report_is_written(chain)


def _fit_covers_the_true_contact(chain):
    d, _ = chain
    fit = yaml.safe_load((d / "results" / "fit.yaml").read_text())
    assert fit["plant"]["friction"]["model"] == "exponential"
    params = fit["fit"]["steps"][0]["parameters"]
    for name, true in TRUE.items():
        lo, hi = params[name]["ci95"]
        assert lo <= true <= hi, (name, lo, hi)
    assert fit["fit"]["steps"][0]["bootstrap"]["draws"]["values"]  # the replicates tune samples


def _tune_ranks_the_candidates_and_writes_the_chosen_design(chain):
    d, res = chain
    with h5py.File(d / "results" / "tune.h5", "r") as f:
        g = f["tune"]
        assert g.attrs["objective"] == "sse:p90"
        assert all(c in g.attrs["constraints"] for c in ("lc_amplitude:p90<=0.1", "V_peak:worst<=10"))
        names = sorted(x.decode() for x in g["summary/name"][()])
        chosen = g.attrs["chosen"]
    assert names == ["lqr", "lqr+ff", "lqr+observer"]
    assert chosen in names
    for f in ("tune.chosen.yaml", "tune.chosen.h5", "tune.chosen.h", "tune.pareto.png"):
        assert (d / "results" / f).exists(), f


def _the_exported_header_closes_the_loop_or_says_why_not(chain):
    d, res = chain
    rep = json.loads((d / "results" / "tune.chosen.sil.json").read_text())
    if find_compiler() is None:
        assert rep["status"] == "skipped" and res["export"].rc == 0
        return
    assert rep["status"] == "pass" and res["export"].rc == 0, res["export"].out
    assert rep["max_rel"] <= 1e-9 and rep["sample_rate_hz"] == 500.0


def _the_report_is_written(chain):
    d, _ = chain
    md = (d / "results" / "report" / "report.md").read_text()
    for section in ("## Summary of runs", "## Sweeps", "## Compensator ranking", "## Identification results"):
        assert section in md, section
