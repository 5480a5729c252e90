"""Golden numbers: record what a fricctl checkout produces, and compare another checkout against it.

    python benchmarks/golden.py record  OUT.json[.gz] [--quick] [--work DIR]
    python benchmarks/golden.py compare GOLDEN.json[.gz] [--quick] [--work DIR] [--rtol 1e-9] [--cross]
    python benchmarks/golden.py diff    GOLDEN.json[.gz] OTHER.json[.gz]   (two recorded files, no run)

The golden files of the layout change (recorded from the commit before it) are
``tests/golden/quick.json`` (``--quick``; compared by ``tests/test_cli.py`` on every test run) and
``tests/golden/full.json.gz`` (full horizons and ``fricctl reproduce --quick``; 12–15 min here at load 2).

``record``/``compare`` run, with the ``fricctl`` importable from the current interpreter:

* every run config under ``configs/`` (not ``configs/sweeps``) through ``fricctl run``; with ``--quick``
  at a 3 s horizon (``--set simulation.t_final=3``), as the test suite does;
* without ``--quick``, also ``fricctl reproduce --quick`` (its sweep tables and its runs).

From each HDF5 result every number is kept: metrics, controller arrays (A, B, K, P, the NOC's
coefficients per degree), solver counters, sweep table columns, and the time series sampled at about
40 instants plus their min/max/mean. Wall-clock times, dates, versions and commit hashes are left out.
``record`` also stores the library versions that produced the numbers (:func:`environment`). ``compare``
prints one line per differing number and exits 1 if any differs. How close is close enough depends on
whether the environment is the recorded one (:func:`tolerance`):

* **same versions** (numpy, scipy, numba, llvmlite, sympy, h5py, Python): every number is compared to
  ``--rtol`` (default 1e-9; the runs are deterministic, so this checks a refactor bit for bit in
  practice), solver counters (steps, nfev, njev, LU decompositions, switches) exactly;
* **other versions**: a number is compared at a tolerance derived from how it was produced. Design
  arrays (LAPACK, sympy) at 1e-8 relative to the array's scale; everything simulated (time series,
  metrics, the AAD's records, the time reached) at ``SIM_FACTOR`` times the run's own solver ``rtol``
  relative to the array's scale (at least 1e-6), with an absolute floor of ``SIM_FACTOR`` times its
  ``atol``; solver counters are not compared (a new LSODA takes other steps to the same accuracy), and
  round-off-decided quantities (a frequency picked from an FFT bin, a sample counted as stuck or not, a
  settling instant on the save grid) get the resolution of their grid. Strings and flags (status,
  stabilised) are always compared exactly.

Complex arrays (the closed-loop eigenvalues) are stored as ``[re, im]`` pairs and compared as sets (an
optimal matching of the two lists), never by LAPACK's output order.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import h5py
import numpy as np

FORMAT = 2
#: libraries whose versions decide the last digits of a result
LIBRARIES = ("numpy", "scipy", "numba", "llvmlite", "sympy", "h5py")
#: solver counters: exact in the recorded environment, not compared elsewhere
COUNTERS = ("n_steps", "nfev", "njev", "nlu", "n_switches", "n_events", "n_samples_solved")
#: design quantities (LAPACK, sympy): no time integration behind them
DESIGN_RTOL = 1e-8
#: a simulated number is compared at SIM_FACTOR × the solver's rtol (and atol) across versions. Measured
#: (tests/golden/quick.json of scipy < 1.17 against scipy 1.17.1, numpy 2.4.6, numba 0.68.1): every run moved
#: by ≤ 7.4e-7 of its scale at rtol 1e-8 (74 × rtol) except the AAD run (lugre_aad: 5.5e-6, its
#: identification fit in between), which needs more than 100 × and passes at 300 ×
SIM_FACTOR = 300.0
SIM_RTOL_FLOOR = 1e-6

ROOT = Path(__file__).resolve().parent.parent
SKIP = ("wall_time", "design_time", "created", "git_commit", "versions", "fricctl_version", "config_sha256",
        "code_fingerprint", "grid_sha256", "definition_sha256", "max_wall_time")
TS_SAMPLES = 40


def _skip(name: str) -> bool:
    leaf = name.rsplit("/", 1)[-1]
    return any(leaf.startswith(s) for s in SKIP)


def _num(v):
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, (str, bool, int)) or v is None:
        return v
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, (float, np.floating, np.integer)):
        return float(v)
    a = np.asarray(v)
    if a.dtype.kind in "OSU":
        return [x.decode() if isinstance(x, bytes) else str(x) for x in a.ravel().tolist()]
    if a.dtype.kind == "c":
        return _complex(a)
    return a.astype(float).ravel().tolist()


def environment() -> dict:
    """Python's and the numerical libraries' versions (those that decide a result's last digits)."""
    from importlib import metadata

    env = {"python": "%d.%d.%d" % sys.version_info[:3]}
    for lib in LIBRARIES:
        try:
            env[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            env[lib] = None
    return env


def _complex(a: np.ndarray) -> dict:
    """A complex array as sorted ``[re, im]`` pairs (an order-free record of a set of eigenvalues)."""
    z = np.asarray(a, complex).ravel()
    pairs = sorted(([float(x.real), float(x.imag)] for x in z), key=lambda p: (round(p[0], 9), round(p[1], 9)))
    return {"complex": pairs}


def _summarise(arr: np.ndarray):
    a = np.asarray(arr)
    if a.dtype.kind in "OSU":
        return _num(a)
    if a.dtype.kind == "c":
        return _complex(a)
    a = a.astype(float)
    if a.size <= 4 * TS_SAMPLES:
        return a.ravel().tolist()
    idx = np.unique(np.linspace(0, a.shape[0] - 1, TS_SAMPLES).astype(int))
    sub = a[idx]
    out = {"samples": sub.ravel().tolist(), "shape": list(a.shape)}
    with np.errstate(all="ignore"):
        out["min"] = np.nanmin(a, axis=0).ravel().tolist()
        out["max"] = np.nanmax(a, axis=0).ravel().tolist()
        out["mean"] = np.nanmean(a, axis=0).ravel().tolist()
    return out


def extract(path: Path) -> dict:
    out: dict = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if _skip(name):
                return
            for k, v in obj.attrs.items():
                if not _skip(k):
                    out[f"{name}@{k}"] = _num(v)
            if isinstance(obj, h5py.Dataset) and name not in ("config", "sweep_config"):
                if obj.shape == ():
                    out[name] = _num(obj[()])
                else:
                    out[name] = _summarise(obj[()])
        for k, v in f.attrs.items():
            if not _skip(k):
                out[f"@{k}"] = _num(v)
        f.visititems(visit)
    return out


def _fricctl(*args, cwd: Path) -> None:
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "fricctl", *map(str, args)], cwd=cwd, env=env,
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"fricctl {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")


def run_configs(quick: bool) -> list[Path]:
    import yaml

    # sweep definitions (configs/sweeps/, and benchmark sweeps such as configs/benchmarks/compensators.yaml) are
    # not run configs
    return sorted(p for p in (ROOT / "configs").rglob("*.yaml") if "sweeps" not in p.relative_to(ROOT / "configs").parts
                  and "axes" not in (yaml.safe_load(p.read_text()) or {}))


def produce(work: Path, quick: bool) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    numbers: dict = {}
    for cfg in run_configs(quick):
        rel = cfg.relative_to(ROOT / "configs").with_suffix("").as_posix()
        out = work / "runs" / f"{rel.replace('/', '__')}.h5"
        extra = ["--set", "simulation.t_final=3"] if quick else []
        print(f"run {rel}", file=sys.stderr, flush=True)
        _fricctl("run", cfg, "-o", out, *extra, cwd=ROOT)
        numbers[f"run/{rel}"] = extract(out)
    if not quick:
        print("reproduce --quick", file=sys.stderr, flush=True)
        rep = work / "reproduce"
        _fricctl("reproduce", "--quick", "-o", rep, "--configs", ROOT / "configs", cwd=ROOT)
        for h5 in sorted(rep.rglob("*.h5")):
            numbers[f"reproduce/{h5.relative_to(rep).as_posix()}"] = extract(h5)
    return numbers


def load(path: Path) -> dict:
    """The results of a golden file (``.json`` or ``.json.gz``); :func:`load_file` also gives its environment."""
    return load_file(path)[0]


def load_file(path: Path) -> tuple[dict, dict | None]:
    """``(results, environment)`` of a golden file; a file of the first format has no environment (None)."""
    data = path.read_bytes()
    doc = json.loads(gzip.decompress(data) if path.suffix == ".gz" else data)
    if doc.get("format") == FORMAT:
        return doc["results"], doc["environment"]
    return doc, None


def same_environment(recorded: dict | None, current: dict | None = None) -> bool:
    """Whether the numbers were recorded with the versions installed now (None: unknown, so not)."""
    return recorded is not None and recorded == (current or environment())


def _flat(prefix, v, out):
    if isinstance(v, dict):
        for k, w in v.items():
            _flat(f"{prefix}.{k}", w, out)
    else:
        out[prefix] = v


def _leaf(key: str) -> str:
    """The quantity's own name: ``metrics@lc_amplitude`` -> ``lc_amplitude``, ``timeseries/u.mean`` -> ``u``."""
    name = key.split(".", 1)[0]
    return name.rsplit("@", 1)[-1].rsplit("/", 1)[-1]


#: quantities decided on a grid (an FFT bin, a save sample): compared across versions at the grid's resolution
#: (absolute, in the quantity's unit; ``None``: the run's save step)
GRID_DECIDED = {"lc_frequency_hz": 0.5, "lc_frequency_theta_hz": 0.5, "after_lc_frequency_hz": 0.5,
                "before_lc_frequency_hz": 0.5, "stuck_fraction": 0.02, "stuck": 1.0, "settle_time_1cm": None}


def tolerance(key: str, record: dict, same_env: bool, rtol: float):
    """``(rtol, atol_floor)`` for one golden entry, or None where it is not compared (see the module
    docstring). ``record`` is the run's golden record (its ``solver@rtol``, ``solver@atol``)."""
    leaf = _leaf(key)
    if same_env:
        return rtol, 0.0
    if leaf in COUNTERS:
        return None
    if key.startswith("controller/") or key.startswith("controller@"):
        return DESIGN_RTOL, 0.0
    if leaf in GRID_DECIDED:
        res = GRID_DECIDED[leaf]
        if res is None:
            res = float(record.get("simulation@dt_save", 0.01) or 0.01)
        return 0.0, res
    s_rtol = float(record.get("solver@rtol", 1e-8) or 1e-8)
    s_atol = float(record.get("solver@atol", 1e-10) or 1e-10)
    return max(SIM_FACTOR * s_rtol, SIM_RTOL_FLOOR), SIM_FACTOR * s_atol


def _scale(A: np.ndarray) -> float:
    """Largest finite magnitude of an array (0 if none)."""
    fin = np.isfinite(A)
    return float(np.abs(A[fin]).max()) if fin.any() else 0.0


def _context_scale(key: str, flat: dict) -> float:
    """The scale a simulated number is relative to across versions: a time series' min/max/mean summary
    that of its samples (a mean near zero of a signal of order one moves by the signal's error, not by a
    fraction of the mean); a scalar metric that of the run's states (an amplitude of 1e-4 rad in a loop
    that swings 0.2 rad carries the loop's absolute error)."""
    base, _, part = key.rpartition(".")
    if part in ("mean", "min", "max") and base + ".samples" in flat:
        return _scale(np.asarray(flat[base + ".samples"], float))
    if "metrics@" in key:
        for k in ("timeseries/state.samples", "timeseries/measured/state_true.samples"):
            if k in flat:
                return _scale(np.asarray(flat[k], float))
    return 0.0


def _match_complex(a: list, b: list) -> float:
    """Largest distance between two sets of complex numbers under their best one-to-one matching,
    relative to the largest magnitude (inf if the counts differ)."""
    from scipy.optimize import linear_sum_assignment

    za = np.array([complex(*p) for p in a])
    zb = np.array([complex(*p) for p in b])
    if za.shape != zb.shape:
        return math.inf
    if za.size == 0:
        return 0.0
    d = np.abs(za[:, None] - zb[None, :])
    r, c = linear_sum_assignment(d)
    return float(d[r, c].max() / max(np.abs(za).max(), 1e-300))


def compare(golden: dict, new: dict, rtol: float, added: list | None = None, same_env: bool = True,
            skipped: list | None = None) -> list[str]:
    """Differences of ``new`` from ``golden`` at :func:`tolerance` (``same_env``: the golden numbers were
    recorded with the versions installed now); entries only ``new`` has are appended to ``added``, entries
    not compared in another environment (solver counters) to ``skipped``."""
    diffs = []
    added = [] if added is None else added
    skipped = [] if skipped is None else skipped
    for run in sorted(set(golden) | set(new)):
        if run not in new:
            diffs.append(f"{run}: missing from the new results")
            continue
        if run not in golden:
            diffs.append(f"{run}: not in the golden file (new result)")
            continue
        g, n = {}, {}
        for k, v in golden[run].items():
            _flat(k, v, g)
        for k, v in new[run].items():
            _flat(k, v, n)
        for k in sorted(set(g) | set(n)):
            if k not in n:
                if k + ".complex" in n:  # a first-format golden file (real parts only): compared below
                    continue
                diffs.append(f"{run}: {k} missing")
                continue
            if k not in g:  # a number the golden run did not store: reported, not a difference
                if k.endswith(".complex") and k[:-8] in g:
                    a = sorted(g[k[:-8]])
                    b = sorted(p[0] for p in n[k])
                    tol = tolerance(k, golden[run], same_env, rtol)
                    err = _match_complex([[x, 0.0] for x in a], [[x, 0.0] for x in b])
                    if tol is not None and err > max(tol[0], 1e-300):
                        diffs.append(f"{run}: {k[:-8]} (real parts) differ by {err:.2e} relative")
                    continue
                added.append(f"{run}: {k}")
                continue
            a, b = g[k], n[k]
            tol = tolerance(k, golden[run], same_env, rtol)
            if isinstance(a, list) and a and isinstance(a[0], str) or isinstance(a, (str, bool)) or \
                    isinstance(b, (str, bool)) or a is None or b is None:
                if a != b:
                    diffs.append(f"{run}: {k}: {str(a)[:80]!r} -> {str(b)[:80]!r}")
                continue
            if tol is None:
                if a != b:
                    skipped.append(f"{run}: {k}")
                continue
            t_rel, t_abs = tol
            if k.endswith(".complex"):
                err = _match_complex(a, b)
                if err > t_rel and not (a == b):
                    diffs.append(f"{run}: {k[:-8]}: eigenvalue sets differ by {err:.2e} relative (tolerance {t_rel:g})")
                continue
            try:
                A = np.asarray(a, dtype=float).ravel()
                B = np.asarray(b, dtype=float).ravel()
            except (TypeError, ValueError):
                if a != b:
                    diffs.append(f"{run}: {k}: {a!r} -> {b!r}")
                continue
            if A.shape != B.shape:
                diffs.append(f"{run}: {k}: shape {A.shape} -> {B.shape}")
                continue
            same_nan = np.isnan(A) == np.isnan(B)
            fin = ~np.isnan(A) & ~np.isnan(B)
            scale = _scale(A) if A.size > 1 else 0.0
            if not same_env:  # across versions: also relative to the scale of what the number summarises
                scale = max(scale, _context_scale(k, g))
            with np.errstate(invalid="ignore"):
                tol_arr = t_rel * np.maximum(np.abs(A), scale) + t_abs + 1e-300
            with np.errstate(invalid="ignore"):
                bad = ~same_nan | (fin & ~(np.abs(A - B) <= tol_arr) & ~(A == B))
            if bad.any():
                i = int(np.argmax(bad))
                rel = abs(A[i] - B[i]) / max(abs(A[i]), 1e-300) if fin[i] else math.nan
                diffs.append(f"{run}: {k}[{i}] {A[i]!r} -> {B[i]!r} (rel {rel:.2e}; {int(bad.sum())} of {A.size} differ;"
                             f" tolerance rtol {t_rel:g}, atol {t_abs:g})")
    return diffs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=["record", "compare", "diff"])
    ap.add_argument("file", type=Path)
    ap.add_argument("other", type=Path, nargs="?", help="diff: a second recorded file, compared against the first")
    ap.add_argument("--quick", action="store_true", help="run configs only, at a 3 s horizon")
    ap.add_argument("--work", type=Path, help="folder for the result files (default: a temporary one)")
    ap.add_argument("--rtol", type=float, default=1e-9, help="tolerance in the recorded environment")
    ap.add_argument("--cross", action="store_true",
                    help="compare at the cross-version tolerances even where the versions match")
    a = ap.parse_args(argv)
    if a.action == "diff":  # two recorded files: no run
        golden, env = load_file(a.file)
        numbers, env2 = load_file(a.other)
        same = same_environment(env, env2) and not a.cross
        skipped: list = []
        diffs = compare(golden, numbers, a.rtol, same_env=same, skipped=skipped)
        for d in diffs:
            print(d)
        print(f"{a.other} against {a.file}: {len(diffs)} difference(s), {len(skipped)} counters not compared "
              f"({'same environment' if same else 'cross-version tolerances'}: {env} -> {env2})")
        return 1 if diffs else 0
    work = a.work or Path(tempfile.mkdtemp(prefix="fricctl-golden-"))
    numbers = produce(work, a.quick)
    if a.action == "record":
        a.file.parent.mkdir(parents=True, exist_ok=True)
        doc = {"format": FORMAT, "environment": environment(), "results": numbers}
        text = json.dumps(doc, indent=0, sort_keys=True, allow_nan=True)
        if a.file.suffix == ".gz":
            a.file.write_bytes(gzip.compress(text.encode()))
        else:
            a.file.write_text(text)
        print(f"recorded {len(numbers)} result files, {sum(len(v) for v in numbers.values())} entries -> {a.file}")
        return 0
    golden, env = load_file(a.file)
    same = same_environment(env) and not a.cross
    added: list = []
    skipped: list = []
    diffs = compare(golden, numbers, a.rtol, added, same_env=same, skipped=skipped)
    print(f"environment: {'as recorded' if same else 'differs from the recorded one'} "
          f"(recorded {env}, now {environment()})")
    if skipped:
        print(f"{len(skipped)} solver counters differ and are not compared across versions")
    for d in diffs:
        print(d)
    if added:
        cols = sorted({k.split(": ", 1)[1] for k in added})
        print(f"{len(added)} entries are new (not in the golden run, not compared): {', '.join(cols[:12])}")
    print(f"{len(numbers)} result files compared against {a.file}: {len(diffs)} difference(s) "
          f"({'rtol ' + format(a.rtol, 'g') if same else 'cross-version tolerances'})")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
