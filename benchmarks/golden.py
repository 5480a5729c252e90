"""Golden numbers: record what a fricctl checkout produces, and compare another checkout against it.

    python benchmarks/golden.py record  OUT.json[.gz] [--quick] [--work DIR]
    python benchmarks/golden.py compare GOLDEN.json[.gz] [--quick] [--work DIR] [--rtol 1e-9]

The golden files of the layout change (recorded from the commit before it) are
``tests/golden/quick.json`` (``--quick``; compared by ``tests/test_cli.py`` on every test run) and
``tests/golden/full.json.gz`` (full horizons and ``fricctl reproduce --quick``; about 5 min here).

``record``/``compare`` run, with the ``fricctl`` importable from the current interpreter:

* every run config under ``configs/`` (not ``configs/sweeps``) through ``fricctl run``; with ``--quick``
  at a 3 s horizon (``--set simulation.t_final=3``), as the test suite does;
* without ``--quick``, also ``fricctl reproduce --quick`` (its sweep tables and its runs).

From each HDF5 result every number is kept: metrics, controller arrays (A, B, K, P, the NOC's
coefficients per degree), solver counters, sweep table columns, and the time series sampled at about
40 instants plus their min/max/mean. Wall-clock times, dates, versions and commit hashes are left out.
``compare`` prints one line per differing number (relative error above ``--rtol``, with an absolute floor
of ``rtol`` times the largest magnitude of that array) and exits 1 if any differs.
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
    return a.astype(float).ravel().tolist()


def _summarise(arr: np.ndarray):
    a = np.asarray(arr)
    if a.dtype.kind in "OSU":
        return _num(a)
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
    """A golden file (``.json`` or ``.json.gz``)."""
    data = path.read_bytes()
    return json.loads(gzip.decompress(data) if path.suffix == ".gz" else data)


def _flat(prefix, v, out):
    if isinstance(v, dict):
        for k, w in v.items():
            _flat(f"{prefix}.{k}", w, out)
    else:
        out[prefix] = v


def compare(golden: dict, new: dict, rtol: float, added: list | None = None) -> list[str]:
    """Differences of ``new`` from ``golden``; entries only ``new`` has are appended to ``added``."""
    diffs = []
    added = [] if added is None else added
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
                diffs.append(f"{run}: {k} missing")
                continue
            if k not in g:  # a number the golden run did not store: reported, not a difference
                added.append(f"{run}: {k}")
                continue
            a, b = g[k], n[k]
            if isinstance(a, list) and a and isinstance(a[0], str) or isinstance(a, str) or isinstance(b, str):
                if a != b:
                    diffs.append(f"{run}: {k}: {str(a)[:80]!r} -> {str(b)[:80]!r}")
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
            scale = np.nanmax(np.abs(A[np.isfinite(A)])) if np.isfinite(A).any() else 0.0
            tol = rtol * np.maximum(np.abs(A), scale if A.size > 1 else 0.0) + 1e-300
            with np.errstate(invalid="ignore"):
                bad = ~same_nan | (fin & ~(np.abs(A - B) <= tol) & ~(A == B))
            if bad.any():
                i = int(np.argmax(bad))
                rel = abs(A[i] - B[i]) / max(abs(A[i]), 1e-300) if fin[i] else math.nan
                diffs.append(f"{run}: {k}[{i}] {A[i]!r} -> {B[i]!r} (rel {rel:.2e}; {int(bad.sum())} of {A.size} differ)")
    return diffs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=["record", "compare"])
    ap.add_argument("file", type=Path)
    ap.add_argument("--quick", action="store_true", help="run configs only, at a 3 s horizon")
    ap.add_argument("--work", type=Path, help="folder for the result files (default: a temporary one)")
    ap.add_argument("--rtol", type=float, default=1e-9)
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="fricctl-golden-"))
    numbers = produce(work, a.quick)
    if a.action == "record":
        a.file.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(numbers, indent=0, sort_keys=True, allow_nan=True)
        if a.file.suffix == ".gz":
            a.file.write_bytes(gzip.compress(text.encode()))
        else:
            a.file.write_text(text)
        print(f"recorded {len(numbers)} result files, {sum(len(v) for v in numbers.values())} entries -> {a.file}")
        return 0
    golden = load(a.file)
    added: list = []
    diffs = compare(golden, numbers, a.rtol, added)
    for d in diffs:
        print(d)
    if added:
        cols = sorted({k.split(": ", 1)[1] for k in added})
        print(f"{len(added)} entries are new (not in the golden run, not compared): {', '.join(cols[:12])}")
    print(f"{len(numbers)} result files compared against {a.file}: {len(diffs)} difference(s) (rtol {a.rtol:g})")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
