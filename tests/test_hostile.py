"""Issue 25: untrusted files and hostile environments.

No write outside the asked place, no device node replaced, one line and exit 2 for names too long,
unwritable folders, full disks and bad batch options; stale locks taken over; workers that die with
their parent. Every case here is built in a temporary folder (no tmpfs, no root).
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import pytest
import yaml

BASE = {
    "plant": {"kind": "cartpole", "friction": {"model": "viscous"}, "initial": {"theta": 0.1}},
    "controller": {"kind": "lqr", "design": {"model": "viscous"}},
    "simulation": {"t_final": 0.2, "dt_save": 0.01},
}


def one_line_error(r, *words):
    """Exit 2, one line on stderr naming each of ``words``, no traceback."""
    assert r.rc == 2, (r.rc, r.err[-2000:])
    lines = [ln for ln in r.err.splitlines() if ln.strip()]
    assert len(lines) == 1, r.err[-2000:]
    assert "Traceback" not in r.err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def write_sweep(folder: Path, name="sw", base={**BASE, "name": "basecfg"}, fname="sw.yaml", **extra) -> Path:
    d = {"base_config": base, "axes": {"plant.initial.theta": [0.1]}, **extra}
    if name is not None:
        d = {"name": name, **d}
    p = folder / fname
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def write_config(folder: Path, name="cfg", **sets) -> Path:
    d = {"name": name, **BASE}
    p = folder / "cfg.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


# ------------------------------------------------------------------ 1. a sweep's name stays in results/

@pytest.mark.parametrize("name", ["../../../sweep_escape", "/tmp/abs_escape", "a/b", "..", "x\\y"])
def test_sweep_name_cannot_escape_the_output_folder(name, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = write_sweep(tmp_path, name=name)
    one_line_error(cli("validate", p), "name")
    one_line_error(cli("sweep", p, "--dry-run"), "name")
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy"), "name")
    assert not (tmp_path / "results").exists()
    assert not Path("/tmp/abs_escape.h5").exists()


def test_sweep_name_through_base_config_cannot_escape(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump({**BASE, "name": "ok_base"}))
    p = tmp_path / "sw2.yaml"
    p.write_text(yaml.safe_dump({"name": "../../escape_file_base", "base": "base.yaml",
                                 "axes": {"plant.initial.theta": [0.1]}}))
    one_line_error(cli("validate", p), "name")
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy"), "name")
    p = write_sweep(tmp_path, name=None, base={**BASE, "name": "../../escape_base"})
    one_line_error(cli("validate", p), "name")
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy"), "name")
    assert not (tmp_path / "results").exists()


def test_sweep_name_through_set_cannot_escape(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = write_sweep(tmp_path, name=None, set={"name": "../escape_set"})  # the base's name, replaced
    one_line_error(cli("validate", p), "name")
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy"), "name")
    cfg = write_config(tmp_path)
    one_line_error(cli("sweep", cfg, "--axis", "plant.initial.theta=[0.1]", "--set", "name=../x", "-q", "--engine", "scipy"), "name")
    assert not (tmp_path / "results").exists()


# ------------------------------------------------------------------ 2. outputs are regular files or new paths

def special_file(kind: str, tmp_path: Path) -> Path:
    """A FIFO, a folder or a character device (a copy of /dev/null's node, root only) in ``tmp_path``.

    The real /dev/null is never used: a regression would turn the machine's /dev/null into a file."""
    p = tmp_path / kind
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "dir":
        p.mkdir()
    elif kind == "device":
        try:
            os.mknod(p, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        except (PermissionError, AttributeError):
            pytest.skip("creating a device node needs root")
    return p


@pytest.mark.parametrize("kind", ["device", "fifo", "dir"])
def test_run_output_must_be_a_regular_file(kind, cli, tmp_path):
    out = special_file(kind, tmp_path)
    cfg = write_config(tmp_path)
    line = one_line_error(cli("run", cfg, "-o", out), str(out))
    assert "regular file" in line or "directory" in line
    if kind == "device":
        assert stat.S_ISCHR(os.stat(out).st_mode)
    assert not any(".tmp" in p.name for p in tmp_path.iterdir())


@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_sweep_output_must_be_a_regular_file(kind, cli, tmp_path):
    out = special_file(kind, tmp_path)
    p = write_sweep(tmp_path)
    one_line_error(cli("sweep", p, "-o", out, "-q", "--engine", "scipy"), str(out), "regular file")
    assert not Path(f"{out}.lock").exists() and not Path(f"{out}.journal").exists()
    if kind == "device":
        assert stat.S_ISCHR(os.stat(out).st_mode)


# ------------------------------------------------------------------ 5. names over 255 bytes

def test_long_config_name_is_one_line(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = write_config(tmp_path, name="n" * 300)
    one_line_error(cli("run", cfg), "name", "bytes")
    one_line_error(cli("validate", cfg), "name", "bytes")


def test_long_sweep_name_is_one_line(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = write_sweep(tmp_path, name="s" * 300)
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy"), "name", "bytes")
    one_line_error(cli("validate", p), "name", "bytes")


def test_long_output_paths_are_one_line(cli, tmp_path):
    cfg = write_config(tmp_path)
    long = tmp_path / ("o" * 300 + ".h5")
    one_line_error(cli("run", cfg, "-o", long), "bytes")
    one_line_error(cli("sweep", write_sweep(tmp_path), "-o", long, "-q", "--engine", "scipy"), "bytes")
    deep = tmp_path / ("d" * 300) / "x.h5"
    one_line_error(cli("run", cfg, "-o", deep), "bytes")
    csv = tmp_path / "data.csv"
    csv.write_text("t,v,F\n0,0,0\n0.1,0.1,0.2\n0.2,0.2,0.4\n0.3,0.3,0.6\n")
    one_line_error(cli("identify", csv, "--model", "coulomb", "-o", tmp_path / ("f" * 300 + ".yaml")), "bytes")
    assert not any(p.name.startswith("ooo") for p in tmp_path.iterdir())


# ------------------------------------------------------------------ 6. report into an unwritable folder, huge CSV cells

def test_identify_csv_field_over_the_csv_limit_is_one_line(cli, tmp_path):
    csv = tmp_path / "huge.csv"
    csv.write_text("t,v,F\n0,0," + "1" * 200_000 + "\n")
    one_line_error(cli("identify", csv, "--model", "coulomb"), str(csv))
    csv.write_text('t,v,F\n0,0,"' + "x" * 200_000 + '"\n')
    one_line_error(cli("identify", csv, "--model", "coulomb"), str(csv))


# ------------------------------------------------------------------ a run file for export and report

@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    from conftest import invoke

    d = tmp_path_factory.mktemp("run")
    cfg = write_config(d)
    r = invoke("run", cfg, "-o", d / "r.h5", "-q")
    assert r.rc == 0, r.err
    return d / "r.h5"


@pytest.mark.parametrize("kind", ["device", "fifo", "dir"])
def test_export_output_must_be_a_regular_file(kind, run_file, cli, tmp_path):
    out = special_file(kind, tmp_path)
    line = one_line_error(cli("export", run_file, "-o", out), str(out))
    assert "regular file" in line or "directory" in line
    if kind == "device":
        assert stat.S_ISCHR(os.stat(out).st_mode)


def test_export_long_output_is_one_line(run_file, cli, tmp_path):
    one_line_error(cli("export", run_file, "-o", tmp_path / ("e" * 300 + ".json")), "bytes")


def test_report_into_an_unwritable_folder_is_one_line(run_file, cli, tmp_path, monkeypatch):
    import fricctl.io.paths as P

    real = os.access
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)  # root ignores the mode: os.access is told the truth a user would see
    monkeypatch.setattr(P.os, "access", lambda p, m, **k: False if Path(p) == ro and m & os.W_OK else real(p, m, **k))
    one_line_error(cli("report", run_file, "-o", ro), str(ro), "not writable")
    assert list(ro.iterdir()) == []


def test_report_write_failure_midway_is_one_line(run_file, cli, tmp_path, monkeypatch):
    import fricctl.report.render as R

    def refuse(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", str(tmp_path / "rep" / "report.md"))

    import fricctl.report

    monkeypatch.setattr(R, "build_report", refuse)
    monkeypatch.setattr(fricctl.report, "build_report", refuse)
    one_line_error(cli("report", run_file, "-o", tmp_path / "rep"), "report.md", "cannot write")
    assert run_file.exists()


def test_report_output_under_a_file_is_one_line(run_file, cli, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    one_line_error(cli("report", run_file, "-o", f / "sub"), str(f / "sub"))
    one_line_error(cli("report", run_file, "-o", f), str(f), "not a folder")


# ------------------------------------------------------------------ 4. batch options: one rule, YAML and command line

BAD_BATCH = [("chunk", -4), ("chunk", 0), ("chunk", 2.5), ("chunk", True), ("chunk", "many"),
             ("rtol", ".nan"), ("rtol", 0), ("rtol", -1e-6), ("rtol", 1.5), ("rtol", 1e-20), ("rtol", ".inf"),
             ("atol", -1), ("atol", ".nan"), ("atol", "abc"), ("max_points", 0), ("max_points", -3),
             ("engine", "turbo"), ("engine", 3)]


@pytest.mark.parametrize("key,value", BAD_BATCH)
def test_bad_batch_option_in_the_sweep_file_is_one_line(key, value, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = tmp_path / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "sw", "base_config": BASE, "axes": {"plant.initial.theta": [0.1]}})
                 + f"batch:\n  {key}: {value}\n")
    line = one_line_error(cli("validate", p), f"batch.{key}", f"{p}:")
    assert ":5:" in line or ":6:" in line or ":7:" in line or "batch" in line
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy") if key != "engine" else cli("sweep", p, "-q"),
                   f"batch.{key}")
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("flag,value", [("--chunk", "0"), ("--chunk", "-4"), ("--rtol", "nan"), ("--rtol", "0"),
                                        ("--rtol", "-1"), ("--rtol", "inf"), ("--atol", "-1"), ("--atol", "nan"),
                                        ("--max-points", "0")])
def test_bad_batch_option_on_the_command_line_is_one_line(flag, value, cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = write_sweep(tmp_path)
    one_line_error(cli("sweep", p, "-q", "--engine", "scipy", flag, value), flag)
    assert not (tmp_path / "results").exists()


def test_the_api_and_sweep_options_get_the_same_rule(tmp_path):
    from fricctl.errors import FricctlError
    from fricctl.sweep import SweepOptions, load_sweep, run_sweep

    sw = load_sweep(write_sweep(tmp_path))
    for opts in (SweepOptions(rtol=float("nan")), SweepOptions(rtol=0.0), SweepOptions(atol=-1.0),
                 SweepOptions(chunk=0)):
        with pytest.raises(FricctlError, match="--(rtol|atol|chunk)"):
            run_sweep(sw, tmp_path / "o.h5", opts)
    assert not (tmp_path / "o.h5").exists()


def test_valid_batch_values_still_load(tmp_path):
    from fricctl.sweep import load_sweep

    p = tmp_path / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "sw", "base_config": BASE, "axes": {"plant.initial.theta": [0.1]}})
                 + "batch: {chunk: 500, rtol: 1e-5, atol: 0, engine: scipy, max_points: 10}\n")
    sw = load_sweep(p)
    assert sw.batch == {"chunk": 500, "rtol": 1e-5, "atol": 0.0, "engine": "scipy", "max_points": 10}


# ------------------------------------------------------------------ 3. a full disk: one line, exit 2, nothing lost

def low_space(monkeypatch, free: int):
    """The file systems report ``free`` bytes available (statvfs, what fricctl checks before HDF5 writes)."""
    import fricctl.io.atomic as A

    class St:
        f_bavail, f_frsize = free, 1

    monkeypatch.setattr(A.os, "statvfs", lambda p: St())


class failing_module:
    """An h5py low-level module whose ``name`` raises HDF5's RuntimeError (as after a failed write)."""

    def __init__(self, real, name, message):
        self._real, self._name, self._message = real, name, message

    def __getattr__(self, n):
        if n == self._name:
            raise RuntimeError(self._message)
        return getattr(self._real, n)


def test_a_bug_in_the_writer_is_not_called_a_disk_problem(tmp_path):
    from fricctl.io.atomic import atomic_h5

    with pytest.raises(RuntimeError, match="a bug"):
        with atomic_h5(tmp_path / "x.h5"):
            raise RuntimeError("a bug")
    assert list(tmp_path.iterdir()) == []


def enospc(*a, **k):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("free", [0, 20_000, 60_000, 200_000, 900_000])
def test_run_on_a_full_disk_is_one_line_and_keeps_the_old_file(free, cli, tmp_path, monkeypatch):
    cfg = write_config(tmp_path)
    out = tmp_path / "r.h5"
    out.write_bytes(b"previous")  # not a fricctl result: replaced only with --force (issue 24), kept on ENOSPC
    low_space(monkeypatch, free)
    one_line_error(cli("run", cfg, "-o", out, "--force"), str(out), "No space left")
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cfg.yaml", "r.h5"]


@pytest.mark.parametrize("where", ["create_dataset", "attrs", "close", "runtime"])
def test_run_whose_hdf5_write_fails_midway_is_one_line(where, cli, tmp_path, monkeypatch):
    import h5py

    cfg = write_config(tmp_path)
    out = tmp_path / "r.h5"
    if where == "create_dataset":
        real = h5py.Group.create_dataset
        calls = []

        def flaky(self, *a, **k):
            calls.append(1)
            if len(calls) > 2:
                raise OSError("Can't write data (file write failed: errno = 28, error message = 'No space left "
                              "on device')")
            return real(self, *a, **k)

        monkeypatch.setattr(h5py.Group, "create_dataset", flaky)
    elif where == "attrs":
        monkeypatch.setattr(h5py.AttributeManager, "__setitem__", enospc)
    elif where == "close":
        import h5py._hl.files as F

        monkeypatch.setattr(F, "h5f", failing_module(F.h5f, "OBJ_LOCAL", "Can't decrement id ref count"))
    else:
        import h5py._hl.group as G

        monkeypatch.setattr(G, "h5g", failing_module(G.h5g, "create", "Slist already enabled?"))
    r = cli("run", cfg, "-o", out)
    monkeypatch.undo()
    one_line_error(r, str(out))
    assert not out.exists()
    assert not any(".tmp" in p.name for p in tmp_path.iterdir()), list(tmp_path.iterdir())


def test_sweep_on_a_full_disk_is_one_line_then_resumes(cli, tmp_path, monkeypatch):
    import fricctl.sweep.stream as S

    p = write_sweep(tmp_path, axes={"plant.initial.theta": [0.05, 0.1, 0.15]})
    out = tmp_path / "s.h5"
    args = ("sweep", p, "-o", out, "-q", "--engine", "scipy", "--chunk", "1")
    calls = []
    real = S._append

    def fill_up(*a):  # the first chunk is written, then the disk is full
        calls.append(1)
        if len(calls) > 1:
            enospc()
        return real(*a)

    monkeypatch.setattr(S, "_append", fill_up)
    r = cli(*args)
    monkeypatch.undo()
    one_line_error(r, "No space left", "journal", "resume")
    r = cli(*args)
    assert r.rc == 0, r.err
    from fricctl.sweep import load_table

    t = load_table(out)
    assert len(t) == 3 and (t["status"] != "pending").all()


@pytest.mark.parametrize("free", [0, 20_000, 60_000, 500_000])
def test_sweep_with_little_free_space_is_one_line(free, cli, tmp_path, monkeypatch):
    p = write_sweep(tmp_path)
    out = tmp_path / "s.h5"
    low_space(monkeypatch, free)
    one_line_error(cli("sweep", p, "-o", out, "-q", "--engine", "scipy"), "No space left")
    monkeypatch.undo()
    assert cli("sweep", p, "-o", out, "-q", "--engine", "scipy").rc == 0


def test_sweep_whose_hdf5_raises_runtime_error_is_one_line(cli, tmp_path, monkeypatch):
    import h5py

    p = write_sweep(tmp_path)
    out = tmp_path / "s.h5"
    assert cli("sweep", p, "-o", out, "-q", "--engine", "scipy").rc == 0
    import h5py._hl.attrs as A

    monkeypatch.setattr(A, "h5a", failing_module(A.h5a, "create", "Can't decrement id ref count"))
    one_line_error(cli("sweep", p, "-o", out, "-q", "--engine", "scipy", "--force"), str(out))


def test_journal_write_failure_is_one_line(cli, tmp_path, monkeypatch):
    from fricctl.sweep.journal import Journal

    p = write_sweep(tmp_path)
    monkeypatch.setattr(Journal, "_atomic_write", staticmethod(enospc))
    one_line_error(cli("sweep", p, "-o", tmp_path / "s.h5", "-q", "--engine", "scipy"), "No space left")


def test_lock_write_failure_leaves_no_lock(cli, tmp_path, monkeypatch):
    import fricctl.io.lock as L

    cfg = write_config(tmp_path)
    monkeypatch.setattr(L.os, "write", enospc)
    one_line_error(cli("run", cfg, "-o", tmp_path / "r.h5"), "No space left")
    monkeypatch.undo()
    assert not (tmp_path / "r.h5.lock").exists()


def test_export_and_identify_on_a_full_disk_are_one_line(run_file, cli, tmp_path, monkeypatch):
    import fricctl.io.atomic as A

    csv = tmp_path / "data.csv"
    csv.write_text("v,F\n" + "".join(f"{v},{0.5 * (1 if v > 0 else -1) + 0.1 * v}\n"
                                      for v in (-2, -1.5, -1, -0.5, 0.5, 1, 1.5, 2)))
    monkeypatch.setattr(A.os, "fsync", enospc)
    one_line_error(cli("export", run_file, "-o", tmp_path / "c.json"), "No space left")
    one_line_error(cli("identify", csv, "--model", "coulomb", "-o", tmp_path / "f.yaml"), "No space left")
    monkeypatch.undo()
    assert not (tmp_path / "c.json").exists() and not (tmp_path / "f.yaml").exists()


def test_report_on_a_full_disk_is_one_line(run_file, cli, tmp_path, monkeypatch):
    import matplotlib.figure

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", enospc)
    monkeypatch.setattr(Path, "write_text", enospc)
    one_line_error(cli("report", run_file, "-o", tmp_path / "rep"), "No space left")
    assert run_file.exists()


# ------------------------------------------------------------------ 7. locks: stale ones taken over, a live non-fricctl pid is not a writer

def _dead_pid() -> int:
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


@pytest.mark.parametrize("holder", ["dead", "pid1", "empty_old", "reused"])
def test_a_stale_lock_is_taken_over_with_one_line(holder, cli, tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "r.h5"
    lock = Path(f"{out}.lock")
    text = {"dead": str(_dead_pid()), "pid1": "1", "empty_old": "", "reused": f"{os.getpid()} 1"}[holder]
    if holder == "reused":  # a live pid (this process) with another start time: the pid was reused
        import subprocess
        import sys

        sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
        text = f"{sleeper.pid} 1"
    lock.write_text(text)
    if holder == "empty_old":
        os.utime(lock, (0, 0))
    try:
        r = cli("run", cfg, "-o", out, "-q")
    finally:
        if holder == "reused":
            sleeper.kill()
            sleeper.wait()
    assert r.rc == 0, r.err
    notes = [ln for ln in r.err.splitlines() if ln.strip()]
    assert len(notes) == 1 and "stale lock" in notes[0], r.err
    assert out.exists() and not lock.exists()


def test_a_live_fricctl_writer_is_still_refused(cli, tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "r.h5"
    from fricctl.io.lock import _lock_text

    import subprocess
    import sys

    # a live process with the lock in the current format (pid and start time): a writer
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        from fricctl.io.lock import _start_time

        Path(f"{out}.lock").write_text(f"{holder.pid} {_start_time(holder.pid)}")
        one_line_error(cli("run", cfg, "-o", out, "-q"), "another fricctl process", str(holder.pid))
    finally:
        holder.kill()
        holder.wait()
    assert _lock_text().split()[0] == str(os.getpid())


def test_a_lock_being_taken_is_not_removed(cli, tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "r.h5"
    Path(f"{out}.lock").write_text("")  # just created by another process, its pid not written yet
    one_line_error(cli("run", cfg, "-o", out, "-q"), "starting to write")
    assert Path(f"{out}.lock").exists()


# ------------------------------------------------------------------ 7. pool workers: die with the parent, quiet on Ctrl-C

def _pool_sweep(tmp_path, n=24):
    import subprocess
    import sys

    base = {**BASE, "plant": {**BASE["plant"], "friction": {"model": "lugre"}},
            "simulation": {"t_final": 4.0, "dt_save": 0.01}}
    p = write_sweep(tmp_path, base=base, axes={"plant.initial.theta": {"linspace": [0.02, 0.2, n]}})
    out = tmp_path / "pool.h5"
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    proc = subprocess.Popen([sys.executable, "-m", "fricctl", "sweep", str(p), "-o", str(out), "--engine", "scipy",
                             "--chunk", "1", "-j", "2", "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, start_new_session=True)
    return proc, out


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


def _wait_for_chunks(proc, out, n=1, timeout=180):
    import time

    jdir = Path(f"{out}.journal")
    t0 = time.time()
    while time.time() - t0 < timeout and proc.poll() is None:
        if len(list(jdir.glob("chunk-*.npz"))) >= n and len(_children(proc.pid)) >= 2:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_pool_workers_die_with_a_killed_parent(tmp_path):
    import signal
    import time

    proc, out = _pool_sweep(tmp_path)
    try:
        if not _wait_for_chunks(proc, out):
            pytest.skip("the sweep ended (or never started) before it could be killed")
        workers = _children(proc.pid)
        assert len(workers) >= 2
        proc.send_signal(signal.SIGKILL)  # the main process alone
        proc.wait(10)
        t0 = time.time()
        while time.time() - t0 < 5 and any(_running(w) for w in workers):
            time.sleep(0.05)
        alive = [w for w in workers if _running(w)]
        assert not alive, f"workers {alive} outlived their parent by 5 s"
    finally:
        for w in _children(proc.pid):
            os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("to_group", [True, False])
def test_ctrl_c_to_a_pool_sweep_is_one_line_fast_and_resumable(to_group, tmp_path, cli):
    import signal
    import time

    # 12 points (~1 s each, two workers): it is interrupted right after its first chunk, and the resume below
    # computes the rest in this process: with 24 points that resume was most of the test's ~30 s
    proc, out = _pool_sweep(tmp_path, n=12)
    if not _wait_for_chunks(proc, out):
        proc.kill()
        pytest.skip("the sweep ended (or never started) before it could be interrupted")
    workers = _children(proc.pid)
    t0 = time.time()
    if to_group:  # a terminal's Ctrl-C: the whole foreground process group
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    took = time.time() - t0
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert took < 4.0, f"took {took:.1f} s to end"  # the target is 2 s; margin for a loaded machine
    assert not any(_running(w) for w in workers)
    r = cli("sweep", *proc.args[4:])
    assert r.rc == 0, r.err
    from fricctl.sweep import load_table

    assert (load_table(out)["status"] != "pending").all()


# ------------------------------------------------------------------ 8. checkpoints by time, not only by count

def _fake_grid(n, batched=True):
    from types import SimpleNamespace

    return SimpleNamespace(groups=[0 if batched else -1] * n, keys=[f"k{i}" for i in range(n)], sweep=None)


def _drain(stream, seconds_per_point):
    sizes = []
    for t in stream:
        sizes.append(len(t["indices"]))
        stream.observe({"rows": [{"engine": "batch-numba"}] * len(t["indices"]),
                        "wall_time": seconds_per_point * len(t["indices"])})
    return sizes


def test_a_slow_grid_is_cut_into_chunks_of_about_ten_seconds():
    from fricctl.sweep.worker import CHUNK_SECONDS, TaskStream

    sizes = _drain(TaskStream(_fake_grid(16), list(range(16)), 256, {}), 1.6)  # 26 s of work: was one chunk
    assert sum(sizes) == 16 and len(sizes) >= 3
    assert max(sizes) * 1.6 <= CHUNK_SECONDS + 1e-9 or max(sizes) == 4
    sizes = _drain(TaskStream(_fake_grid(2000), list(range(2000)), 256, {}), 60.0)  # a minute a point
    assert set(sizes[1:]) == {1}


def test_a_fast_grid_still_gets_large_chunks():
    from fricctl.sweep.worker import TaskStream

    sizes = _drain(TaskStream(_fake_grid(10_000), list(range(10_000)), 1000, {}), 1e-4)
    assert sum(sizes) == 10_000 and sizes[:4] == [4, 16, 64, 256] and max(sizes) == 1000
    assert len(sizes) <= 16


def test_a_first_chunk_slowed_by_compilation_does_not_leave_the_chunks_tiny():
    from fricctl.sweep.worker import TaskStream

    st = TaskStream(_fake_grid(3000), list(range(3000)), 256, {})
    sizes, first = [], True
    for t in st:
        n = len(t["indices"])
        sizes.append(n)
        st.observe({"rows": [{"engine": "batch-numba"}] * n, "wall_time": (120.0 if first else 0.0) + 1e-3 * n})
        first = False
    assert max(sizes) == 256 and len(sizes) < 30


def test_pipelined_start_cuts_a_small_grid_for_every_worker(tmp_path):
    from fricctl.sweep import load_sweep
    from fricctl.sweep.pipeline import PipelinedStart

    sw = load_sweep(write_sweep(tmp_path, axes={"plant.initial.theta": {"linspace": [0.02, 0.2, 16]}}))
    ps = PipelinedStart(sw, pool=None, chunk=256, workers=2, options={})
    assert ps.limit() <= 4  # was 32: the whole 16-point grid as one chunk on one of the two workers


# ------------------------------------------------------------------ 10. the smaller items

def test_a_boolean_is_not_a_number(cli, tmp_path):
    cfg = tmp_path / "b.yaml"
    cfg.write_text(yaml.safe_dump({"name": "b", **{**BASE, "plant": {**BASE["plant"], "M": True}}}, sort_keys=False))
    one_line_error(cli("validate", cfg), "plant.M", "true is not a number", f"{cfg}:")
    one_line_error(cli("run", write_config(tmp_path), "--set", "plant.M=true"), "plant.M", "not a number")
    assert cli("run", write_config(tmp_path), "--set", "plant.friction.smooth_plant=true", "-o",
               tmp_path / "x.h5").rc in (0, 2)  # a real boolean field is not this check's


def test_a_sweep_with_both_base_and_base_config_is_refused(cli, tmp_path):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump({**BASE, "name": "b"}))
    p = tmp_path / "sw.yaml"
    p.write_text(yaml.safe_dump({"name": "sw", "base": "base.yaml", "base_config": {**BASE, "name": "b"},
                                 "axes": {"plant.initial.theta": [0.1]}}))
    one_line_error(cli("validate", p), "base", "exactly one")


def test_a_repeated_axis_option_is_refused(cli, tmp_path):
    cfg = write_config(tmp_path)
    one_line_error(cli("sweep", cfg, "--axis", "plant.M=[0.5]", "--axis", "plant.M=[0.6]", "--dry-run"),
                   "--axis plant.M", "twice")


def test_a_huge_sample_rate_is_blamed_on_the_rate(cli, tmp_path):
    cfg = tmp_path / "rig.yaml"
    cfg.write_text(yaml.safe_dump({"name": "rig", "rig": {"preset": "quanser_ip02", "sampling": {"rate_hz": 1e12}},
                                   **{k: v for k, v in BASE.items()}}))
    line = one_line_error(cli("validate", cfg), "rig.sampling.rate_hz")
    assert "dt_save" not in line.split("rate_hz", 1)[0]


def test_bootstrap_has_an_upper_bound(cli, tmp_path):
    csv = tmp_path / "d.csv"
    csv.write_text("v,F\n1,1\n2,2\n")
    one_line_error(cli("identify", csv, "--bootstrap", "1000000000", "-o", tmp_path / "f.yaml"), "--bootstrap")


def test_reproduce_only_matching_nothing_names_the_regex(cli, tmp_path):
    root = Path(__file__).resolve().parent.parent / "configs"
    line = one_line_error(cli("reproduce", "--configs", root, "--only", "zzzz", "-o", tmp_path / "rep"), "--only")
    assert "zzzz" in line and "no configs found under paper/" not in line
    assert not (tmp_path / "rep").exists()


def test_a_timeout_of_an_explicit_method_hints_at_a_stiff_one(cli, tmp_path):
    cfg = write_config(tmp_path)
    r = cli("run", cfg, "-o", tmp_path / "s.h5", "--set", "plant.friction.model=lugre",
            "--set", "plant.friction.sigma0=1000000", "--set", "simulation.method=RK45",
            "--set", "simulation.max_wall_time=0.5", "--set", "simulation.t_final=5")
    assert r.rc == 0, r.err
    assert "timeout" in r.out and "Radau" in r.out, r.out


# ------------------------------------------------------------------ generated: sweep files, batch options, outputs, CSV cells

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_SCALE = float(os.environ.get("FRICCTL_FUZZ_SCALE", "1"))
HFUZZ = settings(deadline=None, derandomize=os.environ.get("FRICCTL_FUZZ_RANDOM", "0") != "1", database=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                        HealthCheck.data_too_large])

_junk = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                  st.text(max_size=40), st.lists(st.integers(-3, 3), max_size=3),
                  st.dictionaries(st.text(max_size=5), st.integers(), max_size=2))
_names = st.one_of(st.text(min_size=0, max_size=300), st.sampled_from(["../x", "/abs", "..", "a/b", "n" * 256]))


def _clean_or_one_line(r):
    assert "Traceback" not in r.err, r.err
    assert r.rc in (0, 2), (r.rc, r.err)
    if r.rc == 2:
        assert len([ln for ln in r.err.splitlines() if ln.strip()]) == 1, r.err


@settings(HFUZZ, max_examples=max(1, int(60 * _SCALE)))
@given(name=_names, batch=st.dictionaries(st.sampled_from(["chunk", "rtol", "atol", "engine", "max_points", "x"]),
                                          _junk, max_size=3),
       extra=st.dictionaries(st.sampled_from(["base", "zip", "link", "study", "set", "axes"]), _junk, max_size=2))
def test_generated_sweep_files_are_valid_or_one_line(name, batch, extra, cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    data = {"name": name, "base_config": {**BASE, "name": "b"}, "axes": {"plant.initial.theta": [0.1]}, **extra}
    if batch:
        data["batch"] = batch
    p = d / "sw.yaml"
    try:
        p.write_text(yaml.safe_dump(data, allow_unicode=True))
    except (UnicodeEncodeError, yaml.YAMLError):
        return
    r = cli("validate", p)
    _clean_or_one_line(r)
    if r.rc == 0:  # what validate accepts stays inside results/ (the name is a plain file name)
        from fricctl.sweep import load_sweep

        sw = load_sweep(p)
        out = (d / "results" / f"{sw.name}.h5").resolve()
        assert out.parent == (d / "results").resolve()


@settings(HFUZZ, max_examples=max(1, int(60 * _SCALE)))
@given(flag=st.sampled_from(["--chunk", "--rtol", "--atol", "--max-points"]),
       value=st.one_of(st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                       st.sampled_from(["nan", "inf", "-0", "1e-400", "abc", ""])))
def test_generated_batch_flags_are_taken_or_one_line(flag, value, cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("flag")
    r = cli("sweep", write_sweep(d), "--dry-run", flag, value)
    _clean_or_one_line(r)
    if r.rc == 0:
        from fricctl.sweep.spec import batch_value

        batch_value(flag[2:].replace("-", "_"), float(value) if flag in ("--rtol", "--atol") else int(value))


@settings(HFUZZ, max_examples=max(1, int(40 * _SCALE)))
@given(parts=st.lists(st.one_of(st.sampled_from(["..", ".", "", "x" * 300, "\x00", "a\nb"]), st.text(max_size=20)),
                      min_size=1, max_size=4))
def test_generated_output_paths_stay_where_asked_or_one_line(parts, cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("out")
    work = d / "work"
    work.mkdir()
    cfg = write_config(work)
    target = "/".join(parts) or "."
    r = cli("run", cfg, "-q", "-o", str(work / target)) if "\x00" not in target else None
    if r is None:
        return
    _clean_or_one_line(r)
    written = [p for p in d.rglob("*") if p.is_file() and p != cfg]
    for p in written:  # nothing but the asked file, under the asked path
        assert p.resolve() == (work / target).resolve(), (target, p)


@settings(HFUZZ, max_examples=max(1, int(40 * _SCALE)))
@given(cell=st.one_of(st.text(max_size=50), st.sampled_from(["1" * 140_000, "\x00", '"open', "nan", "1e999"])),
       row=st.integers(1, 8), col=st.integers(0, 1))
def test_generated_csv_cells_fit_or_one_line(cell, row, col, cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("csv")
    rows = [["v", "F"]] + [[str(0.5 * i - 2), str(0.3 * (1 if i > 4 else -1) + 0.1 * i)] for i in range(9)]
    rows[row][col] = cell
    p = d / "d.csv"
    try:
        p.write_text("\n".join(",".join(r) for r in rows) + "\n")
    except UnicodeEncodeError:
        return
    _clean_or_one_line(cli("identify", p, "--model", "coulomb", "-o", d / "f.yaml"))


def test_report_on_a_file_whose_btree_is_damaged_is_one_line(run_file, cli, tmp_path, monkeypatch):
    """h5py raises RuntimeError (not OSError) on some damaged structures (found by benchmarks/hostile.py)."""
    import importlib

    C = importlib.import_module("fricctl.report.collect")

    def damaged(*a, **k):
        raise RuntimeError("Unable to synchronously check link existence (bad symbol table node signature)")

    monkeypatch.setattr(C, "load_run", damaged)
    one_line_error(cli("report", run_file, "-o", tmp_path / "rep"), str(run_file), "bad symbol table")


def test_a_file_on_which_hdf5_loops_for_ever_is_refused(run_file, cli, tmp_path, monkeypatch):
    """Some damaged files make HDF5 loop in C (no signal honoured; found by benchmarks/hostile.py): their
    metadata is walked in a forked child first, killed after PROBE_S. The loop is played by visititems
    sleeping (the child inherits the patch)."""
    import shutil
    import threading
    import time

    import h5py

    import fricctl.io.store as S

    if not hasattr(os, "fork") or threading.active_count() > 1:
        pytest.skip("needs fork in a single-threaded process")
    f = tmp_path / "loops.h5"
    shutil.copyfile(run_file, f)
    monkeypatch.setattr(S, "PROBE_S", 1.0)
    monkeypatch.setattr(h5py.Group, "visititems", lambda self, fn: time.sleep(3600))
    t0 = time.monotonic()
    for argv in (["export", f, "-o", tmp_path / "c.json"], ["report", f, "-o", tmp_path / "rep"],
                 ["identify", f, "--model", "coulomb", "-o", tmp_path / "f.yaml"]):
        S._probed.clear()
        one_line_error(cli(*argv), str(f), "did not end")
    assert time.monotonic() - t0 < 30
    monkeypatch.undo()
    S._probed.clear()
    assert cli("export", f, "-o", tmp_path / "c.json").rc == 0  # a sound file passes the probe


def test_an_absurd_worker_count_is_one_line(cli, tmp_path):
    """--workers 99999999999999999999 was an OverflowError traceback (found by benchmarks/hostile.py)."""
    one_line_error(cli("sweep", write_sweep(tmp_path), "--engine", "scipy", "-q", "--workers",
                       "99999999999999999999"), "--workers")
    one_line_error(cli("sweep", write_sweep(tmp_path), "--engine", "scipy", "-q", "--workers", "100000"), "--workers")
