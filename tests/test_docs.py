"""The documentation points at things that exist.

* every relative link in README.md and docs/*.md resolves to a file, and its ``#anchor`` to a heading;
* every repository path named in their visible text (``fricctl/…``, ``tests/…``, ``configs/…``, ``benchmarks/…``,
  ``docs/…``; ``*``, ``<name>`` and ``{a,b}`` as wildcards) exists, and every dotted name
  ``fricctl.a.b.c`` imports;
* every "docs/physics.md § Heading" cited anywhere in the repository, and every "§ Heading" inside
  physics.md and architecture.md, is a ``##`` heading of docs/physics.md.

docs/config.md is generated from the config models (``fricctl schema --markdown``): its links are
checked, its paths are not (they name the generator's own module).
"""

from __future__ import annotations

import importlib
import itertools
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
GENERATED = {ROOT / "docs" / "config.md"}
PHYSICS = ROOT / "docs" / "physics.md"
#: headings the package's comments cite (BRIEF of issue 10); they must stay exactly so
CITED_HEADINGS = ("Plant", "Friction", "Smooth approximations", "Controllers", "AAD compensator", "Metrics")

_COMMENT = re.compile(r"<!--.*?-->", re.S)
_FENCE = re.compile(r"^```.*?^```", re.S | re.M)
_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
_PATH = re.compile(r"(?<![\w./~-])((?:fricctl|tests|configs|benchmarks|docs)/[\w./<>*{},-]*)")
_DOTTED = re.compile(r"(?<![\w./-])(fricctl(?:\.\w+)+)")
_SECTION = re.compile(r"§\s*([^§\n]+)")


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def headings(path: Path, level: str = "#") -> list[str]:
    text = _FENCE.sub("", path.read_text())
    return [m.group(2).strip() for m in re.finditer(r"^(#+)\s+(.*)$", text, re.M)
            if level == "#" or m.group(1) == level]


def broken_links(path: Path) -> list[str]:
    out = []
    for target in _LINK.findall(_FENCE.sub("", path.read_text())):
        if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            out.append(f"{target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in {slug(h) for h in headings(dest)}:
            out.append(f"{target} (no heading #{anchor})")
    return out


def _expand(pattern: str) -> list[str]:
    """``a{b,c}d`` → [abd, acd]; ``<name>`` → ``*``."""
    pattern = re.sub(r"<[^>]*>", "*", pattern)
    parts = re.split(r"\{([^{}]*)\}", pattern)
    choices = [[p] if i % 2 == 0 else p.split(",") for i, p in enumerate(parts)]
    return ["".join(c) for c in itertools.product(*choices)]


def missing_paths(text: str, root: Path = ROOT) -> list[str]:
    """Paths named in the visible text (HTML comments, e.g. ``<!-- verify: … -->`` notes, are not)."""
    out = []
    for token in _PATH.findall(_COMMENT.sub("", text)):
        token = token.rstrip(".,")
        if not all(list(root.glob(p.rstrip("/"))) for p in _expand(token)):
            out.append(token)
    return sorted(set(out))


def unresolved_names(text: str) -> list[str]:
    out = []
    for name in sorted(set(m.rstrip(".") for m in _DOTTED.findall(text))):
        parts = name.split(".")
        for k in range(len(parts), 0, -1):  # the longest prefix that is a module
            rel = Path(*parts[:k])
            if (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file():
                break
        else:
            out.append(name)
            continue
        obj = importlib.import_module(".".join(parts[:k]))
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                out.append(name)
                break
            obj = getattr(obj, attr)
    return out


def bad_sections(text: str, known: list[str]) -> list[str]:
    """Each ``§ X`` must start with a known heading."""
    return [m.strip() for m in _SECTION.findall(text) if not any(m.startswith(h) for h in known)]


def _citations(text: str) -> list[str]:
    """The ``§ …`` parts of "physics.md § A / § B" citations."""
    out = []
    for line in re.findall(r"physics\.md\s*(§[^\n]*)", text):
        first, *rest = line.split("/ §")
        out.append(first.lstrip("§ ").strip())
        out += [r.strip() for r in rest]
    return out


# ----------------------------------------------------------------------------- the checkers themselves


def test_checkers_find_planted_errors(tmp_path):
    (tmp_path / "a.md").write_text("# Top\n\n## Hard friction: stick and slip\n\n[ok](a.md#hard-friction-stick-and-slip) "
                                   "[bad](nope.md) [anchor](a.md#nope) [web](https://example.org/x)\n")
    assert broken_links(tmp_path / "a.md") == ["nope.md (no such file)", "a.md#nope (no heading #nope)"]
    (tmp_path / "fricctl" / "sim").mkdir(parents=True)
    (tmp_path / "fricctl" / "sim" / "status.py").write_text("")
    text = "see `fricctl/sim/status.py`, fricctl/sim/<x>.py, fricctl/{sim,nope}/, `fricctl/gone.py` <!-- fricctl/x.py -->."
    assert missing_paths(text, tmp_path) == ["fricctl/gone.py", "fricctl/{sim,nope}/"]
    assert unresolved_names("`fricctl.sim.status.Status` and fricctl.sim.status.Nope") == ["fricctl.sim.status.Nope"]
    assert bad_sections("§ Plant, § Metrics (x), § Nowhere", ["Plant", "Metrics"]) == ["Nowhere"]
    assert _citations("docs/physics.md § Plant / § Friction, seed eq. 3") == ["Plant", "Friction, seed eq. 3"]


# ----------------------------------------------------------------------------- the repository's docs


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_relative_links_resolve(doc):
    assert not broken_links(doc), f"{doc.name}: broken links: {broken_links(doc)}"


@pytest.mark.parametrize("doc", [d for d in DOCS if d not in GENERATED], ids=lambda p: p.name)
def test_named_paths_exist(doc):
    text = doc.read_text()
    missing = missing_paths(text)
    assert not missing, f"{doc.name} names paths that do not exist: {missing}"
    bad = unresolved_names(text)
    assert not bad, f"{doc.name} names modules or objects that do not import: {bad}"


def test_physics_has_the_cited_headings():
    h2 = headings(PHYSICS, "##")
    assert [h for h in CITED_HEADINGS if h not in h2] == []


def test_section_references_are_headings_of_physics():
    h2 = headings(PHYSICS, "##")
    for doc in (PHYSICS, ROOT / "docs" / "architecture.md"):
        text = _FENCE.sub("", doc.read_text())
        text = re.sub(r"physics\.md\s*§", "§", text)
        assert not bad_sections(text, h2), f"{doc.name}: § references without a heading: {bad_sections(text, h2)}"


def test_code_citations_of_physics_are_headings():
    h2 = headings(PHYSICS, "##")
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    bad = []
    for f in files:
        path = ROOT / f
        if path.suffix not in (".py", ".md", ".yaml", ".toml", ".txt") or not path.is_file() or f.endswith("test_docs.py"):
            continue
        for cite in _citations(path.read_text(errors="replace")):
            if not any(cite.startswith(h) for h in h2):
                bad.append(f"{f}: § {cite[:40]}")
    assert not bad, "citations of docs/physics.md sections that do not exist: " + "; ".join(bad)
