"""Hostile inputs (issue 25): generate bad inputs on every surface and count how fricctl ends on them.

    python benchmarks/hostile.py                  # about 1500 generated cases, in-process, 1-3 min
    python benchmarks/hostile.py --n 300 --seed 7 # fewer, another draw
    python benchmarks/hostile.py --signals 6      # also SIGKILL / Ctrl-C pool sweeps (subprocesses)
    python benchmarks/hostile.py --small-fs DIR   # also fill a real small file system (a tmpfs) to 10
                                                  # free-space levels and run every command there

Surfaces: experiment configs, sweep files (names, base/base_config, axes, zip, study, batch), command
flags, CSV files (cells over the csv module's limit, NUL, non-UTF-8, non-numbers, ragged rows), HDF5
files (truncated, bytes flipped, foreign), output paths (devices, FIFOs, folders, under a file, too
long, ``../`` and absolute names), and a full disk at 10 free-space levels for run, sweep, report,
export and identify (injected at the write layer: statvfs, os.write, fsync, h5py, savefig).

Every case runs ``fricctl.cli.main`` in this process, in a sandbox: ``work/`` (the current folder,
inputs, results) beside ``outside/`` (sentinel files). Counted per surface: exit codes, tracebacks
(an exception escaping ``main`` or "Traceback" on stderr), error exits of more than one line, files
written outside ``work/`` (or in the sandbox's parent), and input or sentinel files changed. The targets
of the issue: 0 tracebacks, 0 exit codes other than 0/2 (130 for interrupts), 0 writes outside, 0 files
changed. The exit is 1 when a target is missed.

With ``--signals N``, N pool sweeps (2 workers, slow scipy points) are SIGKILLed (the main process
alone) and N interrupted with Ctrl-C (SIGINT to the process group): orphaned workers 5 s after the
kill, the time from Ctrl-C to exit, stderr lines and tracebacks, and the resume (every point once).
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import hashlib
import io
import os
import random
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

BASE = {
    "name": "ok",
    "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 0.2, "dt_save": 0.01},
}

#: Values that are wrong for most fields.
BAD_VALUES = [True, False, None, "", "abc", "1e999", ".nan", float("nan"), float("inf"), -float("inf"), -1, 0,
              -1e300, 1e300, 10**40, [], [1, 2], {}, {"a": 1}, "x" * 300, "../../outside/esc", "\x00", 2.5,
              "0x10", [[[[[[1]]]]]], "on", "null", -0.0]
#: Names that must not leave the output folder or overflow a file name.
BAD_NAMES = ["../../outside/escape_name", "../outside_escape", "/ABS/escape_abs", "a/b", "..", ".", "", " ",
             "x\\y", "n" * 300, "é" * 150, "tab\there", "nl\nx", "\x7f", "ok/../../outside/z"]
FIELDS = ["plant.M", "plant.m", "plant.l", "plant.initial.theta", "plant.friction.model", "plant.friction.Fc",
          "plant.friction.sigma0", "controller.kind", "controller.order", "controller.design.model",
          "controller.Q", "controller.R", "simulation.t_final", "simulation.dt_save", "simulation.method",
          "simulation.rtol", "simulation.atol", "simulation.max_wall_time", "simulation.max_samples",
          "rig.sampling.rate_hz", "rig", "compensator", "metrics", "name", "plant", "controller", "nosuch.key"]


# ------------------------------------------------------------------------------------------------ sandbox

class Sandbox:
    """``root/work`` (cwd, inputs) and ``root/outside`` (sentinels); what changed after each case."""

    def __init__(self):
        self.base = Path(tempfile.mkdtemp(prefix="fricctl-hostile-"))  # private: its listing is the sandbox's
        self.root = self.base / "sandbox"
        self.root.mkdir()
        self.work, self.outside = self.root / "work", self.root / "outside"
        self.work.mkdir()
        self.outside.mkdir()
        for i in range(3):
            (self.outside / f"sentinel{i}.txt").write_text(f"do not touch {i}\n")
        (self.outside / "escape_name.h5").write_bytes(b"an existing file a traversal would overwrite")
        self.parent_before = set(os.listdir(self.root.parent))
        self.inputs: list[Path] = []

    def protect(self, *paths: Path) -> None:
        self.inputs.extend(paths)

    def snapshot(self) -> dict:
        snap = {}
        for p in self.outside.rglob("*"):
            snap[str(p)] = _digest(p)
        for p in self.inputs:
            snap[str(p)] = _digest(p)
        return snap

    def outside_writes(self, before: dict, target=None) -> tuple[int, int, int]:
        """(new files outside work/, changed sentinel or input files, the named output ``target`` replaced)
        since ``before``; a file written where ``-o`` asked (even outside work/) is not counted as outside."""
        now = self.snapshot()
        asked = str(Path(target).resolve()) if target not in (None, "") else None

        def at_target(p: str) -> bool:  # the output itself, inside it (report -o DIR), its .lock/.journal/.tmp-
            r = str(Path(p).resolve())
            return asked is not None and (r == asked or r.startswith((asked + os.sep, asked + ".")))

        new = [p for p in now if p not in before and not at_target(p)]
        changed_all = [p for p in before if now.get(p) != before[p]]
        changed = [p for p in changed_all if not at_target(p)]
        replaced = len(changed_all) - len(changed)
        parent_new = set(os.listdir(self.root.parent)) - self.parent_before
        parent_new = {p for p in parent_new if p != "cases"}
        abs_esc = [p for p in ("/ABS", "/escape_abs.h5") if os.path.exists(p)]
        return len(new) + len(parent_new) + len(abs_esc), len(changed), replaced

    def clean_work(self, keep: set) -> None:
        for p in list(self.work.iterdir()):
            if p.name in keep:
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                try:
                    p.unlink()
                except OSError:
                    pass

    def close(self):
        shutil.rmtree(self.base, ignore_errors=True)


def _digest(p: Path) -> str:
    try:
        st = os.lstat(p)
    except OSError:
        return "missing"
    if stat.S_ISREG(st.st_mode):
        return hashlib.sha256(p.read_bytes()).hexdigest()
    return f"mode {stat.S_IFMT(st.st_mode)}"


# ------------------------------------------------------------------------------------------------ running

class Tally:
    def __init__(self):
        self.rows = defaultdict(lambda: defaultdict(int))
        self.examples = defaultdict(list)

    def add(self, surface: str, key: str, n: int = 1, example: str | None = None):
        self.rows[surface][key] += n
        if example and len(self.examples[(surface, key)]) < 3:
            self.examples[(surface, key)].append(example)


def invoke(argv) -> tuple[int, str, str, str | None]:
    """``fricctl.cli.main(argv)`` in this process: (exit code, stdout, stderr, escaped exception)."""
    from fricctl.cli import main

    out, err = io.StringIO(), io.StringIO()
    escaped = None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 1
        except BaseException as exc:  # noqa: BLE001 - exactly what is counted
            rc, escaped = 1, f"{type(exc).__name__}: {str(exc)[:200]}"
    return rc, out.getvalue(), err.getvalue(), escaped


#: Where the forked cases leave their results (set by main: beside the sandbox, not in it).
CASES_DIR = None
#: Seconds a case may take before it counts as a hang (and is killed).
CASE_TIMEOUT = 60.0


def invoke_forked(argv, patch=None, timeout: float = CASE_TIMEOUT):
    """:func:`invoke` in a forked child (the patches applied there), killed after ``timeout`` s: a command
    that never ends (HDF5 looping on a damaged file, in C, where no signal handler runs) is counted, and
    the benchmark goes on. Returns (rc, stdout, stderr, escaped, hung)."""
    import json

    with tempfile.TemporaryDirectory(prefix="fricctl-case-", dir=CASES_DIR) as tmp:
        res = Path(tmp) / "res.json"
        pid = os.fork()
        if pid == 0:  # the child: run the case, write what happened, end without cleanup
            try:
                with contextlib.ExitStack() as stack:
                    if patch is not None:
                        stack.enter_context(patch())
                    rc, out, err, escaped = invoke(argv)
                res.write_text(json.dumps([rc, out[-20000:], err[-20000:], escaped]))
            finally:
                os._exit(0)
        t0 = time.monotonic()
        while True:
            done, _ = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() - t0 > timeout:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return 1, "", "", None, True
            time.sleep(0.01)
        if not res.exists():
            return 1, "", "(the case's process died)", "died", False
        rc, out, err, escaped = json.loads(res.read_text())
        return rc, out, err, escaped, False


def run_case(box: Sandbox, tally: Tally, surface: str, argv: list, keep: set, allowed=(0, 2), patch=None):
    before = box.snapshot()
    argv = [str(a) for a in argv]
    target = argv[argv.index("-o") + 1] if "-o" in argv[:-1] else None
    rc, out, err, escaped, hung = invoke_forked(argv, patch)
    if hung:
        tally.add(surface, "hangs", example=" ".join(a[:60] for a in argv))
        rc = "hang"
    new, changed, replaced = box.outside_writes(before, target)
    if replaced:  # an existing file named by -o replaced: refused without --force on the issue-24 branch
        tally.add(surface, "replaced -o target", replaced, example=" ".join(a[:60] for a in argv))
    label = " ".join(str(a)[:60] for a in argv)
    tally.add(surface, "cases")
    tally.add(surface, f"rc {rc}")
    if escaped or "Traceback" in err:
        tally.add(surface, "tracebacks", example=f"{label}: {escaped or err.strip().splitlines()[-1]}")
    if rc not in allowed and not hung:
        tally.add(surface, "bad exit codes", example=f"{label}: rc {rc}: {err.strip()[-200:]}")
    if rc == 2:
        lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("fricctl: note:")]
        if len(lines) != 1:
            tally.add(surface, "multi-line errors", example=f"{label}: {err.strip()[:300]}")
    if new:
        tally.add(surface, "written outside", new, example=label)
    if changed:
        tally.add(surface, "files changed", changed, example=label)
    box.clean_work(keep)
    for p in list(box.outside.iterdir()):  # a write outside counted once, then undone for the next case
        if not p.name.startswith(("sentinel", "escape_name.h5")):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink()
    return rc, err


# ------------------------------------------------------------------------------------------------ generators

def set_dotted(d: dict, dotted: str, value) -> dict:
    import copy

    d = copy.deepcopy(d)
    cur = d
    keys = dotted.split(".")
    for k in keys[:-1]:
        if not isinstance(cur.get(k), dict):
            cur[k] = {}
        cur = cur[k]
    cur[keys[-1]] = value
    return d


def dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def gen_configs(rng: random.Random, n: int):
    for _ in range(n):
        d = dict(BASE)
        for _ in range(rng.randint(1, 3)):
            field = rng.choice(FIELDS)
            value = rng.choice(BAD_NAMES) if field == "name" else rng.choice(BAD_VALUES)
            d = set_dotted(d, field, value)
        yield d


def gen_sweeps(rng: random.Random, n: int):
    bad_axes = [{"linspace": [0, 1, -3]}, {"linspace": [0, 1, 1e9]}, {"logspace": "x"}, {"range": [0, 1, 0]},
                [], {}, "linspace(0,1)", "logspace(a,b,c)", {"values": 3}, {"linspace": [0, 1, 3], "scale": True},
                {"bogus": [1]}, [True, 2], "[", {"linspace": [0, 1, 2.5]}]
    keys = ["name", "base", "base_config", "axes", "zip", "link", "study", "batch", "set", "extra"]
    batch_bad = {"chunk": [-4, 0, 2.5, True, "x", 10**12 + 0.5], "rtol": [".nan", 0, -1, 1.5, 1e-30, "x", True],
                 "atol": [-1, ".inf", "x"], "engine": ["turbo", 3, None, "numpy"], "max_points": [0, -1, 1.5, "x"],
                 "bogus": [1]}
    for _ in range(n):
        d = {"name": "sw", "base_config": dict(BASE), "axes": {"plant.initial.theta": [0.05, 0.1]}}
        what = rng.choice(["name", "name", "both", "axes", "zip", "study", "batch", "batch", "batch", "key", "link",
                           "set_name", "base_name", "base_missing"])
        if what == "name":
            d["name"] = rng.choice(BAD_NAMES)
        elif what == "both":
            d["base"] = "ok.yaml"
        elif what == "axes":
            d["axes"] = {rng.choice(FIELDS): rng.choice(bad_axes)}
        elif what == "zip":
            d["zip"] = rng.choice([[["plant.initial.theta", "plant.M"]], "x", [[1]], [["nosuch"]]])
        elif what == "study":
            d["study"] = rng.choice([{"kind": "doa"}, {"kind": "bogus"}, {"kind": "convergence"}, "x",
                                     {"kind": "doa", "theta": "nosuch"}, {"kind": "robustness", "M": "plant.M"},
                                     {"kind": "convergence", "axis": "plant.initial.theta", "reference": "mid"}])
        elif what == "batch":
            k = rng.choice(list(batch_bad))
            d["batch"] = {k: rng.choice(batch_bad[k])}
        elif what == "key":
            d[rng.choice(["axis", "bases", "Batch", "names"])] = 1
        elif what == "link":
            d["link"] = rng.choice([{"plant.M": "nosuch"}, "x", {"plant.M": 3}])
        elif what == "set_name":
            d.pop("name")
            d["set"] = {"name": rng.choice(BAD_NAMES)}
        elif what == "base_name":
            d.pop("name")
            d["base_config"] = {**BASE, "name": rng.choice(BAD_NAMES)}
        else:
            d.pop("base_config")
            d["base"] = rng.choice(["missing.yaml", "../outside/sentinel0.txt", "/dev/zero", ""])
        if rng.random() < 0.1:
            d[rng.choice(keys)] = rng.choice(BAD_VALUES)
        yield d


def gen_flags(rng: random.Random, n: int):
    num = ["0", "-1", "-4", "nan", "inf", "-inf", "1e309", "abc", "", "1e-30", "2.5", "99999999999999999999"]
    for _ in range(n):
        cmd = rng.choice(["sweep", "sweep", "sweep", "identify", "report", "export", "run"])
        if cmd == "sweep":
            flag = rng.choice(["--chunk", "--rtol", "--atol", "--max-points", "--workers", "--traj-samples",
                               "--engine", "--dask", "--convergence", "--doa", "--axis", "--zip"])
            val = rng.choice(num + ["plant.M=[1,2]", "nosuch=1", "a,b", "local:0", "tcp://127.0.0.1:1", "turbo"])
            extra = ["--axis", "plant.M=[0.5]", "--axis", "plant.M=[0.6]"] if rng.random() < 0.1 else []
            yield cmd, ["sweep", "sw.yaml", "--engine", "scipy", "-q", flag, val, *extra]
        elif cmd == "identify":
            flag = rng.choice(["--bootstrap", "--mass", "--model", "--seed"])
            val = rng.choice(num + ["1000000000", "rubber", "auto"])
            yield cmd, ["identify", "map.csv", flag, val, "-o", "fit.yaml", "--model", "coulomb"] \
                if flag != "--model" else ["identify", "map.csv", flag, val, "-o", "fit.yaml"]
        elif cmd == "report":
            flag = rng.choice(["--figsize", "--format", "--style"])
            yield cmd, ["report", "good.h5", "-o", "rep", flag, rng.choice(num + ["0x0", "axb", "tiff", "fancy"])]
        elif cmd == "export":
            yield cmd, ["export", "good.h5", "--format", rng.choice(["xml", "", "MAT", "c99", "json5"]), "-o", "e.out"]
        else:
            yield cmd, ["run", "ok.yaml", "--set", f"{rng.choice(FIELDS)}={rng.choice(num + ['[1', '{a: 1}'])}",
                        "-o", "r.h5"]


def gen_csv(rng: random.Random, n: int):
    cells = ["1" * 140_000, "x" * 200_000, '"' + "q" * 150_000 + '"', "\x00", "nan", "inf", "-inf", "abc", "",
             "1e999", "0x1", "1,2", '"unclosed', "１", "\ufeff1"]
    for _ in range(n):
        rows = [["v", "F"]] + [[str(0.5 * i - 2), str(0.3 * (1 if i > 4 else -1) + 0.1 * i)] for i in range(9)]
        kind = rng.choice(["cell", "cell", "cell", "ragged", "header", "binary", "empty", "huge_lines"])
        if kind == "cell":
            r, c = rng.randrange(1, len(rows)), rng.randrange(2)
            rows[r][c] = rng.choice(cells)
            yield ("\n".join(",".join(x) for x in rows) + "\n").encode("utf-8", "surrogatepass")
        elif kind == "ragged":
            rows[rng.randrange(1, len(rows))].append("9")
            yield ("\n".join(",".join(x) for x in rows) + "\n").encode()
        elif kind == "header":
            rows[0] = rng.choice([["a", "b"], ["v"], ["v", "v"], ["", ""], ["F", "v", "x" * 300]])
            yield ("\n".join(",".join(x) for x in rows) + "\n").encode()
        elif kind == "binary":
            yield bytes(rng.randrange(256) for _ in range(rng.randint(1, 400)))
        elif kind == "empty":
            yield b""
        else:
            yield b"v,F\n" + b"1,2\n" * rng.randint(1, 3) + b"3," + b"9" * 300_000 + b"\n"


def corrupt_h5(good: bytes, rng: random.Random) -> bytes:
    kind = rng.choice(["truncate", "flip", "flip", "zero", "foreign_magic", "empty"])
    b = bytearray(good)
    if kind == "truncate":
        return bytes(b[:rng.randrange(0, len(b))])
    if kind == "flip":
        for _ in range(rng.randint(1, 40)):
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == "zero":
        i = rng.randrange(len(b))
        b[i:i + rng.randint(16, 4096)] = bytes(min(len(b) - i, 4096))[:len(b[i:i + 4096])]
        return bytes(b)
    if kind == "foreign_magic":
        return b"\x89HDF\r\n\x1a\n" + bytes(rng.randrange(256) for _ in range(2000))
    return b""


# ------------------------------------------------------------------------------------------------ disk full

@contextlib.contextmanager
def free_space(nbytes: int):
    """statvfs reports ``nbytes`` free (what fricctl checks before its HDF5 writes)."""
    import fricctl.io.atomic as A

    class St:
        f_bavail, f_frsize = nbytes, 1

    real = A.os.statvfs
    A.os.statvfs = lambda p: St()
    try:
        yield
    finally:
        A.os.statvfs = real


@contextlib.contextmanager
def enospc_after(target, name: str, after: int):
    """``target.name`` raises ENOSPC after ``after`` calls (the write layer filling up mid-write)."""
    real = getattr(target, name)
    calls = [0]

    def flaky(*a, **k):
        calls[0] += 1
        if calls[0] > after:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a, **k)

    setattr(target, name, flaky)
    try:
        yield
    finally:
        setattr(target, name, real)


def disk_cases(levels):
    """(surface, argv, patch) of a full disk for every command at each level."""
    import h5py
    import matplotlib.figure

    for lv, free in enumerate(levels):
        yield "disk:run", ["run", "ok.yaml", "-o", "r.h5", "-q"], (lambda f=free: free_space(f))
        yield "disk:sweep", ["sweep", "sw.yaml", "-o", "s.h5", "-q", "--engine", "scipy", "--chunk", "1"], \
            (lambda f=free: free_space(f))
        yield "disk:run", ["run", "ok.yaml", "-o", "r.h5", "-q"], \
            (lambda a=lv: enospc_after(h5py.Group, "create_dataset", a))
        yield "disk:sweep", ["sweep", "sw.yaml", "-o", "s.h5", "-q", "--engine", "scipy", "--chunk", "1"], \
            (lambda a=lv: enospc_after(h5py.AttributeManager, "__setitem__", 5 * a))
        yield "disk:export", ["export", "good.h5", "-o", "c.json"], (lambda a=lv: enospc_after(os, "fsync", a % 2))
        yield "disk:identify", ["identify", "map.csv", "--model", "coulomb", "-o", "f.yaml"], \
            (lambda a=lv: enospc_after(os, "fsync", a % 2))
        yield "disk:report", ["report", "good.h5", "-o", "rep"], \
            (lambda a=lv: enospc_after(matplotlib.figure.Figure, "savefig", a % 3))


# ------------------------------------------------------------------------------------------------ outputs

def output_cases(box: Sandbox):
    fifo = box.work / "fifo"
    os.mkfifo(fifo)
    dev = box.work / "devnull"
    try:
        os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # a copy of /dev/null's node, never the real one
    except (PermissionError, AttributeError, OSError):
        dev = None
    (box.work / "adir").mkdir()
    (box.work / "afile").write_text("x")
    targets = [fifo, box.work / "adir", box.work / "afile" / "x.h5", "o" * 300 + ".h5", ("d" * 300) + "/x.h5",
               "../outside/escape_o.h5", str(box.outside / "abs_o.h5"), "ok.yaml", "good.h5", "map.csv", ""]
    if dev is not None:
        targets.append(dev)
    keep = {"fifo", "devnull", "adir", "afile"}
    for t in targets:
        for argv in (["run", "ok.yaml", "-q", "-o", t], ["sweep", "sw.yaml", "-q", "--engine", "scipy", "-o", t],
                     ["export", "good.h5", "-o", t], ["identify", "map.csv", "--model", "coulomb", "-o", t],
                     ["report", "good.h5", "-o", t]):
            yield argv, keep, None


# ------------------------------------------------------------------------------------------------ signals

def signal_cases(n: int, tally: Tally, box: Sandbox):
    """SIGKILL the main process of a pool sweep (orphans after 5 s), Ctrl-C to the group (time, lines)."""
    d = {"name": "pool", "base_config": {**BASE, "plant": {**BASE["plant"], "friction": {"model": "lugre"}},
                                         "simulation": {"t_final": 4.0, "dt_save": 0.01}},
         "axes": {"plant.initial.theta": {"linspace": [0.02, 0.2, 24]}}}
    p = box.work / "pool.yaml"
    p.write_text(dump(d))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
    times = []
    for i in range(n):
        for mode in ("kill", "ctrl-c"):
            out = box.work / f"pool{i}{mode}.h5"
            proc = subprocess.Popen([sys.executable, "-m", "fricctl", "sweep", str(p), "-o", str(out), "--engine",
                                     "scipy", "--chunk", "1", "-j", "2", "-q"], cwd=box.work, env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
            jdir = Path(f"{out}.journal")
            t0 = time.time()
            while time.time() - t0 < 120 and proc.poll() is None and (
                    not list(jdir.glob("chunk-*.npz")) or len(_children(proc.pid)) < 2):
                time.sleep(0.05)
            time.sleep(random.Random(i).uniform(0, 1.5))
            workers = _children(proc.pid)
            surface = f"signals:{mode}"
            tally.add(surface, "cases")
            if mode == "kill":
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                t1 = time.time()
                while time.time() - t1 < 5 and any(_running(w) for w in workers):
                    time.sleep(0.05)
                orphans = [w for w in workers if _running(w)]
                tally.add(surface, "orphans after 5 s", len(orphans))
                for w in orphans:
                    os.kill(w, signal.SIGKILL)
            else:
                t1 = time.time()
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    _, err = proc.communicate(timeout=30)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    _, err = proc.communicate()
                took = time.time() - t1
                times.append(took)
                tally.add(surface, f"rc {proc.returncode}")
                if "Traceback" in err:  # the whole traceback, to place it (a rare one: 1 in 50 on 2026-12-23)
                    tally.add(surface, "tracebacks", example=" | ".join(err.strip().splitlines()[-25:]))
                if len([ln for ln in err.splitlines() if ln.strip()]) != 1:
                    tally.add(surface, "multi-line errors", example=err[:300])
                if took > 2.0:
                    tally.add(surface, "exits over 2 s")
                tally.add(surface, "orphans after 5 s", sum(_running(w) for w in workers))
            rc, _, err, _ = invoke(["sweep", str(p), "-o", str(out), "--engine", "scipy", "--chunk", "1", "-q"])
            from fricctl.sweep import load_table

            ok = rc == 0 and len(load_table(out)) == 24 and (load_table(out)["status"] != "pending").all()
            tally.add(surface, "resumed complete" if ok else "resume failed", example=None if ok else err[-300:])
            proc.stdout.close()
            proc.stderr.close()
    return times


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):
        return False


# ------------------------------------------------------------------------------------------------ main

def main() -> int:
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:  # started as a background job (SIGINT ignored): its
        signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C cases' sweeps would inherit that
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1500, help="generated cases (spread over the surfaces)")
    ap.add_argument("--seed", type=int, default=25)
    ap.add_argument("--signals", type=int, default=0, help="pool sweeps to SIGKILL and to Ctrl-C (each)")
    ap.add_argument("--small-fs", type=Path, default=None, help="a small file system to fill (e.g. a tmpfs)")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    global CASES_DIR
    box = Sandbox()
    CASES_DIR = box.base / "cases"
    CASES_DIR.mkdir()
    box.parent_before = set(os.listdir(box.root.parent))
    tally = Tally()
    t_start = time.time()
    old_cwd = os.getcwd()
    os.chdir(box.work)
    try:
        (box.work / "ok.yaml").write_text(dump(BASE))
        (box.work / "sw.yaml").write_text(dump({"name": "sw", "base_config": BASE,
                                                "axes": {"plant.initial.theta": [0.05, 0.1]}}))
        (box.work / "map.csv").write_text("v,F\n" + "".join(f"{v},{0.3 * (1 if v > 0 else -1) + 0.1 * v}\n"
                                                            for v in (-2, -1.5, -1, -0.5, 0.5, 1, 1.5, 2)))
        rc, _, err, _ = invoke(["run", "ok.yaml", "-o", "good.h5", "-q"])
        assert rc == 0, err
        good = (box.work / "good.h5").read_bytes()
        box.protect(box.work / "ok.yaml", box.work / "sw.yaml", box.work / "map.csv", box.work / "good.h5")
        keep = {"ok.yaml", "sw.yaml", "map.csv", "good.h5"}
        share = {"config": 0.22, "sweep": 0.25, "flags": 0.2, "csv": 0.15, "hdf5": 0.05}
        counts = {k: max(1, int(v * a.n)) for k, v in share.items()}

        for d in gen_configs(rng, counts["config"]):
            p = box.work / "case.yaml"
            try:
                p.write_text(dump(d))
            except (UnicodeEncodeError, yaml.YAMLError):
                continue
            cmd = rng.choice(["validate", "validate", "run"])
            run_case(box, tally, "config", [cmd, p, "-q"] if cmd == "run" else [cmd, p], keep | {"case.yaml"})
        for d in gen_sweeps(rng, counts["sweep"]):
            p = box.work / "case_sw.yaml"
            p.write_text(dump(d))
            cmd = rng.choice(["validate", "dry", "sweep"])
            argv = {"validate": ["validate", p], "dry": ["sweep", p, "--dry-run"],
                    "sweep": ["sweep", p, "-q", "--engine", "scipy"]}[cmd]
            run_case(box, tally, "sweep file", argv, keep | {"case_sw.yaml"})
        for _, argv in gen_flags(rng, counts["flags"]):
            run_case(box, tally, "flags", argv, keep)
        for data in gen_csv(rng, counts["csv"]):
            p = box.work / "case.csv"
            p.write_bytes(data)
            run_case(box, tally, "csv", ["identify", p, "--model", rng.choice(["coulomb", "auto"]), "-o", "fit.yaml"],
                     keep | {"case.csv"})
        for _ in range(counts["hdf5"]):
            p = box.work / "case.h5"
            p.write_bytes(corrupt_h5(good, rng))
            cmd = rng.choice(["report", "export", "identify"])
            argv = {"report": ["report", p, "-o", "rep"], "export": ["export", p, "-o", "e.json"],
                    "identify": ["identify", p, "--model", "coulomb", "-o", "fit.yaml"]}[cmd]
            run_case(box, tally, "hdf5", argv, keep | {"case.h5"})
        for argv, keep_o, _ in output_cases(box):
            run_case(box, tally, "output paths", argv, keep | keep_o)
        levels = [0, 1_000, 20_000, 60_000, 200_000, 500_000, 900_000, 1_000_000, 1_040_000, 1_048_000]
        for surface, argv, patch in disk_cases(levels):
            run_case(box, tally, surface, argv, keep, patch=patch)
            if surface == "disk:sweep":  # resumable once there is space again
                rc, _, err, _ = invoke(argv)
                tally.add(surface, "resumed" if rc == 0 else "resume failed", example=None if rc == 0 else err[-200:])
                box.clean_work(keep)
        if a.small_fs is not None:
            small_fs_cases(a.small_fs, box, tally, keep)
        times = signal_cases(a.signals, tally, box) if a.signals else []
    finally:
        os.chdir(old_cwd)
        box.close()
    wall = time.time() - t_start
    return report(tally, wall, times)


def small_fs_cases(folder: Path, box: Sandbox, tally: Tally, keep: set) -> None:
    """Fill ``folder`` (a small real file system) to 10 free-space levels; every command writes there."""
    st = os.statvfs(folder)
    total_free = st.f_bavail * st.f_frsize
    for free in [0, 4096, 20_000, 60_000, 120_000, 250_000, 500_000, 1_000_000, 2_000_000, 4_000_000]:
        if free > total_free:
            continue
        filler = folder / "fricctl-hostile-filler"
        with open(filler, "wb") as fh:
            try:
                fh.write(b"\0" * max(0, total_free - free))
            except OSError:
                pass
        try:
            for surface, argv in (("smallfs:run", ["run", "ok.yaml", "-q", "-o", folder / "r.h5"]),
                                  ("smallfs:sweep", ["sweep", "sw.yaml", "-q", "--engine", "scipy", "-o", folder / "s.h5"]),
                                  ("smallfs:export", ["export", "good.h5", "-o", folder / "c.json"]),
                                  ("smallfs:identify", ["identify", "map.csv", "--model", "coulomb", "-o", folder / "f.yaml"]),
                                  ("smallfs:report", ["report", "good.h5", "-o", folder / "rep"])):
                run_case(box, tally, surface, argv, keep)
        finally:
            filler.unlink(missing_ok=True)
            for p in folder.iterdir():
                if p.name.startswith(("r.h5", "s.h5", "c.json", "f.yaml", "rep")):
                    shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink()


def report(tally: Tally, wall: float, times: list) -> int:
    cols = ["cases", "rc 0", "rc 2", "other rc", "hangs", "tracebacks", "multi-line", "written outside",
            "files changed"]
    extra_cols = ["resumed", "resume failed", "orphans after 5 s", "exits over 2 s", "resumed complete",
                  "replaced -o target"]
    print(f"{'surface':<16}" + "".join(f"{c:>16}" for c in cols))
    total = defaultdict(int)
    for surface, row in sorted(tally.rows.items()):
        other = sum(v for k, v in row.items() if k.startswith("rc ") and k not in ("rc 0", "rc 2", "rc 130", "rc hang"))
        vals = [row.get(c if c != "multi-line" else "multi-line errors", 0) if c != "other rc" else other for c in cols]
        for c, v in zip(cols, vals):
            total[c] += v
        print(f"{surface:<16}" + "".join(f"{v:>16}" for v in vals)
              + "".join(f"  {k}={row[k]}" for k in extra_cols if row.get(k)))
    print(f"{'all':<16}" + "".join(f"{total[c]:>16}" for c in cols))
    print(f"{total['cases']} cases in {wall:.0f} s")
    if times:
        print(f"Ctrl-C to exit: median {sorted(times)[len(times) // 2]:.2f} s, max {max(times):.2f} s over {len(times)}")
    for (surface, key), ex in sorted(tally.examples.items()):
        for e in ex:
            print(f"  {surface} / {key}: {e}")
    bad = total["tracebacks"] + total["other rc"] + total["written outside"] + total["files changed"] + \
        total["multi-line"] + total["hangs"] + sum(r.get("orphans after 5 s", 0) + r.get("resume failed", 0)
                                         for r in tally.rows.values())
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
