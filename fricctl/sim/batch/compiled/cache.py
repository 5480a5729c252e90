"""Where numba caches the compiled integrator: a folder keyed by the *content* of its sources.

numba's default cache sits in ``__pycache__`` beside each source file and is checked against that
file's path, size and modification time. For this package that is wrong twice over:

* a fresh clone, a new virtual environment or a reinstall of the *same* code compiles the
  integrator again (about 75–90 s per kind on the project's 2-core machine), because the path or
  the modification times differ;
* numba checks a cached function against its own file only, not the modules it calls, so an edit
  of ``field.py`` or :mod:`fricctl.control.law` would keep ``engine.py``'s old machine code.

:class:`ContentCacheLocator` puts the cache of every module of this package in
``$FRICCTL_CACHE/numba/<digest>`` (default ``~/.cache/fricctl``), ``digest`` the SHA-256 of all
the package's sources, of ``fricctl/control/law.py`` and of the numba version. Any edit gives a
new folder (nothing stale is ever loaded); the same code anywhere on the machine shares one.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

HERE = Path(__file__).resolve().parent


def cache_root() -> Path:
    """``$FRICCTL_CACHE`` (default ``~/.cache/fricctl``)."""
    return Path(os.environ.get("FRICCTL_CACHE", Path.home() / ".cache" / "fricctl"))


@lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 (16 hex digits) of this package's sources, fricctl/control/law.py and numba's version."""
    import numba

    import fricctl.control.law as law

    h = hashlib.sha256(numba.__version__.encode())
    for p in sorted(HERE.glob("*.py")) + [Path(law.__file__).resolve()]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def install() -> None:
    """Put :class:`ContentCacheLocator` first in numba's list of cache locators (once)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # numba ≥ 0.61 / older
    cls = _locator_class(caching)
    if cls not in impl._locator_classes:
        impl._locator_classes.insert(0, cls)


@lru_cache(maxsize=1)
def _locator_class(caching):
    base = getattr(caching, "_CacheLocator")

    class ContentCacheLocator(base):
        """numba cache locator for this package's functions (see the module docstring)."""

        def __init__(self, py_func, py_file):
            self._lineno = py_func.__code__.co_firstlineno
            self._path = str(cache_root() / "numba" / source_digest())

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return source_digest()  # the folder is already keyed by content

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve().parent != HERE:
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # not writable: numba's own locators decide
            return self

    return ContentCacheLocator


__all__ = ["cache_root", "source_digest", "install"]


install()
