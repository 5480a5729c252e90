"""The Python examples of docs/api.md and the README run as printed (issue 24), and every value shown after a
``#`` is what they give, to the digits shown.

The blocks run in order in one namespace, from a folder that holds the repository's ``configs`` (a symlink):
whatever they write lands there, and the test checks it is all under ``results/``. A comment that reads as a
Python literal (``# 0.237178…``, ``# ('noc', 3, [...])  (a note)``) is compared with the line's value: strings,
booleans and integers exactly, a float to one unit of its last shown digit. A call signature
(``fricctl.run(config, *, …) -> Run``) is documentation, not code. The blocks that run sweeps (numba
kernels, a minute or more on a cold cache) run under ``-m slow``; the others always.
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SIGNATURE = re.compile(r"^\s*fricctl\.\w+\(.*", re.S)


def blocks(doc: Path) -> list[str]:
    """The ```python blocks of ``doc``, in order, signatures left out."""
    out = re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)
    return [b for b in out if not (SIGNATURE.match(b) and re.search(r"\)\s*->\s*\w", b))]


def needs_sweep(block: str) -> bool:
    return bool(re.search(r"fricctl\.sweep\(|\b(sig|theta|doa|s)\.(plot|table|kind|to_xarray)\b", block))


def missing_extra(block: str) -> str:
    """The optional extra a block needs that is not installed (``""``: none)."""
    import importlib.util

    for module, used in (("control", r"import control|\.statespace\("), ("xarray", r"\.to_xarray\(")):
        if re.search(used, block) and importlib.util.find_spec(module) is None:
            return module
    return ""


def _literal(comment: str):
    """The Python literal a comment starts with (``…`` and a trailing note after two spaces dropped), or
    raise ValueError."""
    text = comment.strip()
    for cut in (len(text), *[m.start() for m in re.finditer(r"\s{2,}|\s\(", text)]):
        head = text[:cut].strip().rstrip("…")
        try:
            return ast.literal_eval(head), text[:cut].strip().endswith("…")
        except (ValueError, SyntaxError):
            continue
    raise ValueError(comment)


def _same(value, shown, prefix: bool) -> bool:
    if isinstance(shown, (tuple, list)):
        return (isinstance(value, (tuple, list)) and len(value) == len(shown)
                and all(_same(v, s, prefix) for v, s in zip(value, shown)))
    if isinstance(shown, float) and not isinstance(value, bool):
        digits = len(repr(shown).split(".")[1]) if "." in repr(shown) else 0
        return abs(float(value) - shown) <= 10.0 ** -digits  # one unit of the last digit shown
    if hasattr(value, "item"):
        value = value.item()
    return value == shown and type(value) is type(shown) or (isinstance(shown, str) and str(value) == shown)


def run_blocks(code_blocks, ns: dict) -> int:
    """Execute each block statement by statement; check the literal comments; return how many were checked."""
    checked = 0
    for block in code_blocks:
        tree = ast.parse(block)
        lines = block.splitlines()
        for node in tree.body:
            src = ast.get_source_segment(block, node)
            last = lines[node.end_lineno - 1]
            comment = last.split("  # ", 1)[1] if "  # " in last else ""
            shown = None
            if comment and isinstance(node, ast.Expr):
                try:
                    shown = _literal(comment)
                except ValueError:
                    shown = None
            if isinstance(node, ast.Expr):
                value = eval(compile(ast.Expression(node.value), "<doc>", "eval"), ns)  # noqa: S307
                if shown is not None:
                    assert _same(value, *shown), f"{src!r} gives {value!r}, the docs show {comment!r}"
                    checked += 1
            else:
                out = io.StringIO()
                with contextlib.redirect_stdout(out):
                    exec(compile(ast.Module([node], []), "<doc>", "exec"), ns)  # noqa: S102
                whole = "\n".join(lines[node.lineno - 1:node.end_lineno])  # with the comments
                for call in re.findall(r"print\((\w+)\)\s+# (.*)", whole):  # print(x)  # what it prints
                    assert call[1].strip() in out.getvalue(), (src, out.getvalue())
                    checked += 1
    return checked


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    monkeypatch.chdir(tmp_path)
    import matplotlib

    matplotlib.use("Agg")
    yield tmp_path
    written = [p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file() and "configs" not in p.parts]
    assert all(p.parts[0] == "results" for p in written), f"written outside results/: {written}"


def test_api_md_examples_run_and_show_what_they_give(workdir):
    code = [b for b in blocks(ROOT / "docs" / "api.md") if not needs_sweep(b) and not missing_extra(b)]
    ns: dict = {}
    assert run_blocks(code, ns) >= 8
    assert (workdir / "results" / "lqr_lugre_5s.h5").exists() and (workdir / "results" / "controller.h").exists()


@pytest.mark.slow
def test_api_md_sweep_examples_run(workdir):
    ns: dict = {}
    assert run_blocks([b for b in blocks(ROOT / "docs" / "api.md") if not missing_extra(b)], ns) >= 10


def test_the_readme_api_snippet_writes_only_under_results():
    """Every path the README's Python snippet writes (savefig, output, save) is under results/."""
    code = "\n".join(b for b in blocks(ROOT / "README.md") if "import fricctl" in b)
    assert code, "no Python API snippet in the README"
    writes = re.findall(r"(?:savefig|save|output=|export\([^,]+,)\s*\(?\s*\"([^\"]+)\"", code)
    writes += re.findall(r"fricctl\.sweep\(\s*\"[^\"]+\",\s*\"([^\"]+)\"", code)
    assert writes and all(w.startswith("results/") for w in writes), writes


@pytest.mark.slow
def test_the_readme_api_snippet_runs(workdir):
    code = [b for b in blocks(ROOT / "README.md") if "import fricctl" in b]
    run_blocks(code, {})
