"""Where numba caches the compiled integrator: a folder keyed by the *content* of its sources.

numba's default cache sits in ``__pycache__`` beside each source file and is checked against that
file's path, size and modification time. For this package that is wrong twice over:

* a fresh clone, a new virtual environment or a reinstall of the *same* code compiles the
  integrator again (about 75–90 s per kind on the project's 2-core machine), because the path or
  the modification times differ;
* numba checks a cached function against its own file only, not the modules it calls, so an edit
  of ``field.py`` or :mod:`fricctl.control.law` would keep ``engine.py``'s old machine code.

:class:`ContentCacheLocator` puts the cache of every module of this package in
``$FRICCTL_CACHE/numba/<digest>`` (default ``~/.cache/fricctl``), ``digest`` the SHA-256 of the
package's compiled sources (not :data:`NOT_COMPILED`), of ``fricctl/control/law.py`` and of the numba
version. Any edit gives a new folder (nothing stale is ever loaded); the same code anywhere on the
machine shares one.

Only the entry points of :mod:`.engine` and :mod:`.implicit` and the functions compiled for an explicit signature (the
placeholders, the generated physics and compensators) are cached; the functions they call are not. An
entry point's cache entry holds its whole machine code, callees included, so nothing is lost; and numba
updates a function's index by read–modify–write, so two processes compiling *different* kinds at once
(``fricctl.sim.batch.compiled.build.prepare``, two pool workers) would otherwise race on the index of a
shared callee and could map one kind's key to the other's code. The compiled metrics (``fricctl/analysis/compiled.py``) go to
``numba/metrics-<digest of that file>``, not into the installed package's ``__pycache__``.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: modules of this package that numba never compiles (glue, the compile's own bookkeeping, threads): an
#: edit of them must not recompile the kernels, so they are not part of the digest
NOT_COMPILED = frozenset({"__init__.py", "build.py", "threads.py"})
#: the compiled metrics (one file, no compiled callee elsewhere): cached under their own digest
METRICS = HERE.parent.parent.parent / "analysis" / "compiled.py"


def cache_root() -> Path:
    """``$FRICCTL_CACHE`` (default ``~/.cache/fricctl``)."""
    return Path(os.environ.get("FRICCTL_CACHE", Path.home() / ".cache" / "fricctl"))


_REFUSED: dict = {}


def refusal(root: Path) -> str | None:
    """Why ``root`` may not hold compiled code this process loads (None: it may). The cache holds machine
    code and pickles that are loaded without further question, so it must be private: owned by this user
    and writable by nobody else (created 0700). ``FRICCTL_CACHE_SHARED=1`` accepts a group-writable folder
    for a cluster whose members trust each other (docs/cluster.md § A shared kernel cache)."""
    try:
        root.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = root.stat()
    except OSError as e:
        return f"cannot be created or read ({e.strerror})"
    if not hasattr(os, "getuid"):  # pragma: no cover - not POSIX
        return None
    if st.st_uid != os.getuid():
        return f"belongs to another user (uid {st.st_uid})"
    others = st.st_mode & (0o002 if os.environ.get("FRICCTL_CACHE_SHARED") == "1" else 0o022)
    if others:
        return f"is writable by {'others' if st.st_mode & 0o002 else 'its group'} (mode {st.st_mode & 0o777:o})"
    if not os.access(root, os.W_OK):
        return "is not writable"
    return None


def trusted_root() -> Path:
    """:func:`cache_root` where :func:`refusal` allows it, else a private folder of this process (removed
    at exit: the kernels compile again in the next process), said once on stderr."""
    root = cache_root()
    key = str(root)
    if key not in _REFUSED:
        why = refusal(root)
        if why is None:
            _REFUSED[key] = None
        else:
            import atexit
            import shutil
            import sys
            import tempfile

            tmp = Path(tempfile.mkdtemp(prefix="fricctl-kernels-"))
            atexit.register(shutil.rmtree, tmp, True)
            _REFUSED[key] = tmp
            print(f"fricctl: the kernel cache {root} {why}: not used; kernels are compiled for this process only. "
                  "Make it private (chmod 700) or set FRICCTL_CACHE to a folder of your own", file=sys.stderr)
    return _REFUSED[key] or root


@lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 (16 hex digits) of this package's sources, fricctl/control/law.py and numba's version."""
    import numba

    import fricctl.control.law as law

    h = hashlib.sha256(numba.__version__.encode())
    for p in sorted(q for q in HERE.glob("*.py") if q.name not in NOT_COMPILED) + [Path(law.__file__).resolve()]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


@lru_cache(maxsize=1)
def metrics_digest() -> str:
    """SHA-256 (16 hex digits) of fricctl/analysis/compiled.py and numba's version."""
    import numba

    return hashlib.sha256(numba.__version__.encode() + METRICS.read_bytes()).hexdigest()[:16]


def install() -> None:
    """Put :class:`ContentCacheLocator` first in numba's list of cache locators (once), and silence numba's
    ``NumbaIRAssumptionWarning``: after the ``inline="always"`` functions of the kernels and metrics are
    inlined, numba's SSA pass finds their first assignments outside the caller's scope and asks the user
    to report it as a numba bug (24 such blocks in one ``fricctl reproduce``). It is a pedantic check of
    numba's own IR, not a fault of the compiled code (the golden numbers are reproduced bit for bit), and
    nothing a fricctl user can act on."""
    import warnings

    from numba.core import caching
    from numba.core.errors import NumbaIRAssumptionWarning

    warnings.filterwarnings("ignore", category=NumbaIRAssumptionWarning)

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # numba ≥ 0.61 / older
    cls = _locator_class(caching)
    if cls not in impl._locator_classes:
        impl._locator_classes.insert(0, cls)


@lru_cache(maxsize=1)
def _locator_class(caching):
    base = getattr(caching, "_CacheLocator")

    class ContentCacheLocator(base):
        """numba cache locator for this package's functions (see the module docstring)."""

        def __init__(self, py_func, py_file, metrics=False):
            self._py_file = py_file  # numba's "cannot cache" warning names it
            self._lineno = py_func.__code__.co_firstlineno
            self._digest = metrics_digest() if metrics else source_digest()
            self._path = str(trusted_root() / "numba" / (("metrics-" if metrics else "") + self._digest))

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return self._digest  # the folder is already keyed by content

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            path = Path(py_file).resolve()
            if path.parent != HERE and path != METRICS:
                return None
            self = cls(py_func, py_file, metrics=path == METRICS)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # not writable: numba's own locators decide
            return self

    return ContentCacheLocator


__all__ = ["cache_root", "trusted_root", "refusal", "source_digest", "metrics_digest", "install"]


install()
