"""A new user's first minutes: fresh clone, fresh venv, empty caches — how long until the first line and
the first result (issue 26's targets). Prints one table; nothing here is a test.

    python benchmarks/cold_start.py [--work DIR] [--ci] [--skip-install]

Steps, each a whole process, timed from its start, with the time its first output line appeared:

1. ``pip install -c requirements/lock.txt .`` into a fresh venv (from a ``git clone`` of this checkout's HEAD);
2. ``fricctl run configs/lugre_aad.yaml`` with an empty ``FRICCTL_CACHE`` (the headline run; target ≤ 30 s);
3. ``fricctl sweep configs/sweeps/sigmoid_a.yaml`` on that cache (target ≤ 60 s, first line ≤ 2 s naming the
   compile);
4. the same sweep again, warm (``--force``);
5. an edit outside the kernels' sources (a comment appended to ``fricctl/report/render.py`` of the installed
   copy): the kernel digest must not change, and the sweep again must compile nothing;
6. with ``--ci``: ``.ci/run`` on another fresh clone with an empty cache (target ≤ 4 min, pytest ≤ 3 min).

The machine's load average is printed beside every step: on a shared 2-core machine a compile takes 2–4 ×
longer at load 4 than at load 1.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load() -> str:
    try:
        return "%.1f" % os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return "?"


def timed(cmd: list[str], cwd: Path, env: dict) -> dict:
    """Run ``cmd``; wall time, time of the first output line (stdout or stderr), that line, exit code, and
    the lines that mention compiling."""
    t0 = time.perf_counter()
    first: list = []
    lines: list = []
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         errors="replace")

    def reader(stream):
        buf = ""
        while True:
            ch = stream.read(1)
            if not ch:
                break
            if ch in "\r\n":
                if buf.strip():
                    if not first:
                        first.append((time.perf_counter() - t0, buf.strip()))
                    lines.append(buf.strip())
                buf = ""
            else:
                buf += ch

    ts = [threading.Thread(target=reader, args=(s,), daemon=True) for s in (p.stdout, p.stderr)]
    for t in ts:
        t.start()
    rc = p.wait()
    for t in ts:
        t.join()
    wall = time.perf_counter() - t0
    return {"wall": wall, "first_t": first[0][0] if first else float("nan"), "first": first[0][1] if first else "",
            "rc": rc, "compiling": [ln for ln in lines if "compil" in ln], "tail": lines[-3:], "lines": lines}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, help="folder for the clone, venv and cache (default: a temporary one)")
    ap.add_argument("--ci", action="store_true", help="also time .ci/run on a fresh clone (about 5 min)")
    a = ap.parse_args(argv)
    work = a.work or Path(tempfile.mkdtemp(prefix="fricctl-cold-"))
    work.mkdir(parents=True, exist_ok=True)
    clone, venv, cache = work / "clone", work / "venv", work / "cache"
    for p in (clone, venv, cache):
        shutil.rmtree(p, ignore_errors=True)
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    env = {**os.environ, "FRICCTL_CACHE": str(cache)}
    env.pop("PYTHONPATH", None)
    rows = []

    def step(name, cmd, cwd=clone, target=""):
        ld = load()
        r = timed(cmd, cwd, env)
        rows.append((name, r, ld, target))
        log = work / f"step{len(rows)}.log"  # the whole output, to read a failure
        log.write_text("\n".join(r["lines"]) + "\n")
        if r["rc"] != 0:
            print(f"  {name} FAILED (rc {r['rc']}); its output: {log}; last lines:", *r["tail"], sep="\n    ",
                  flush=True)
        print(f"  {name}: {r['wall']:.1f} s (rc {r['rc']}), first line at {r['first_t']:.1f} s: {r['first'][:90]}",
              flush=True)
        return r

    step("pip install (fresh venv, the lock)", ["bash", "-c", f"python3 -m venv {venv} && {venv}/bin/pip install -q "
                                                "-c requirements/lock.txt ."])
    fricctl = str(venv / "bin" / "fricctl")
    step("first run lugre_aad", [fricctl, "run", "configs/lugre_aad.yaml", "-o", str(work / "aad.h5")], target="≤ 30 s")
    step("first sweep sigmoid_a", [fricctl, "sweep", "configs/sweeps/sigmoid_a.yaml", "-o", str(work / "s.h5")],
         target="≤ 60 s, first line ≤ 2 s")
    step("warm sweep sigmoid_a", [fricctl, "sweep", "configs/sweeps/sigmoid_a.yaml", "-o", str(work / "s.h5"),
                                  "--force"])
    py = str(venv / "bin" / "python")
    digest = [py, "-c", "from fricctl.sim.batch.compiled.cache import source_digest as d; print(d())"]
    before = subprocess.run(digest, env=env, capture_output=True, text=True).stdout.strip()
    site = subprocess.run([py, "-c", "import fricctl, pathlib; print(pathlib.Path(fricctl.__file__).parent)"],
                          env=env, capture_output=True, text=True, cwd=work).stdout.strip()
    with open(Path(site) / "report" / "render.py", "a") as f:
        f.write("\n# an edit outside the kernels' sources (benchmarks/cold_start.py)\n")
    after = subprocess.run(digest, env=env, capture_output=True, text=True).stdout.strip()
    r = step("sweep after an edit in report/", [fricctl, "sweep", "configs/sweeps/sigmoid_a.yaml", "-o",
                                                 str(work / "s.h5"), "--force"], target="compiles nothing")
    r["first"] = f"digest {before} -> {after}; compile lines: {len(r['compiling'])}"
    if a.ci:
        ci_clone = work / "ci"
        shutil.rmtree(ci_clone, ignore_errors=True)
        subprocess.run(["git", "clone", "-q", str(ROOT), str(ci_clone)], check=True)
        env["FRICCTL_CACHE"] = str(work / "ci-cache")
        step(".ci/run (fresh clone, venv, cache)", ["bash", ".ci/run"], cwd=ci_clone, target="≤ 4 min")
    print()
    print(f"| step | wall | first line | load | target | compile lines |")
    print("|---|---|---|---|---|---|")
    for name, r, ld, target in rows:
        print(f"| {name} | {r['wall']:.1f} s | {r['first_t']:.1f} s | {ld} | {target} | {len(r['compiling'])} |")
    print(f"\nwork folder: {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
