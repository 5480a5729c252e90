"""The package's shape: no import cycle inside ``fricctl/``, short modules, no reference outside the repository.

Imports are read from the source (``ast``), lazy ones inside functions included: a cycle that only
closes at call time still couples the two modules. The implicit import of a package's ``__init__``
by its submodules is not counted (``a/b.py`` importing ``a.c`` does not make ``a/b.py`` depend on
``a/__init__.py``), explicit ``from a import x`` is.
"""

from __future__ import annotations

import ast
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "fricctl"
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    mods = {}
    for f in PKG.rglob("*.py"):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = f
    return mods


def _imports(name: str, path: Path, mods: dict) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            # the longest module prefix of the target that is a fricctl module
            while t and t not in mods:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]

    def strong(v):  # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in edges:
        if v not in index:
            strong(v)
    return comps


def test_cycle_finder_finds_a_cycle():
    """The checker itself: a planted cycle a → b → c → a is found, a DAG is not."""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_no_import_cycle_inside_the_package():
    mods = _modules()
    edges = {m: _imports(m, p, mods) for m, p in mods.items()}
    cycles = _cycles(edges)
    assert not cycles, "import cycles inside fricctl/: " + "; ".join(" ↔ ".join(c) for c in cycles)


def test_modules_are_short():
    long = sorted((sum(1 for _ in p.open()), str(p.relative_to(ROOT))) for p in PKG.rglob("*.py"))
    long = [f"{p} ({n} lines)" for n, p in long if n > MAX_LINES]
    assert not long, f"modules over {MAX_LINES} lines: " + ", ".join(long)


def test_no_reference_to_a_document_outside_the_repository():
    """Docs and code cite the repository's own docs/, never the steering side's design file."""
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    needle = "DESIGN" + ".md"
    hits = [f for f in files if f.endswith((".py", ".md", ".yaml", ".toml", ".txt"))
            and (ROOT / f).is_file() and needle in (ROOT / f).read_text(errors="replace")]
    assert not hits, f"files citing {needle}: {hits}"
