"""``fricctl cache``: the compiled-kernel cache — what is compiled and where (``info``), compile ahead of
time (``build``), remove (``clear``). The cache itself: :mod:`fricctl.sim.batch.compiled.build`."""

from __future__ import annotations

import shutil
from typing import List, Optional

import typer

from fricctl.errors import UserError

cache_app = typer.Typer(help="The compiled-kernel cache: info, build ahead of time, clear.", no_args_is_help=True,
                        add_completion=False)


def _kinds(kinds: list[str] | None, all_: bool) -> list[str]:
    from fricctl.sim.batch.compiled.build import KINDS

    names = list(KINDS.values())
    if all_ or not kinds:
        return names if all_ else ["smooth", "hard"]
    bad = [k for k in kinds if k not in names]
    if bad:
        raise UserError(f"fricctl cache build: unknown kind {bad[0]!r}; expected one of {', '.join(names)}")
    return kinds


@cache_app.command("info")
def info() -> None:
    """What is compiled, where, how large, and how long its compile took."""
    from fricctl.sim.batch.compiled.build import folder, info as kinds_info
    from fricctl.sim.batch.compiled.cache import cache_root

    typer.echo(f"cache: {cache_root()} (FRICCTL_CACHE); kernels of this fricctl: {folder()}")
    for r in kinds_info():
        secs = f"{r['seconds']:.0f} s to compile" if r["seconds"] else ""
        size = f"{r['bytes'] / 1e6:.1f} MB" if r["bytes"] else ""
        typer.echo(f"  {r['kind']:<12} {r['state']:<14} {size:>8}  {secs:<18} {r['what']}")
    others = [p.name for p in (cache_root() / "numba").glob("*") if p.is_dir() and p != folder()] \
        if (cache_root() / "numba").is_dir() else []
    if others:
        typer.echo(f"  {len(others)} folder(s) of other fricctl/numba versions beside it (fricctl cache clear --old)")


@cache_app.command("build")
def build(kinds: Optional[List[str]] = typer.Argument(None, metavar="[KIND]...",
                                                     help="smooth, hard, smooth_comp, hard_comp (default: smooth hard)"),
          all_: bool = typer.Option(False, "--all", help="every kind, the compensators' too")) -> None:
    """Compile the batched integrator ahead of time (once per install), so that no run waits for it."""
    from fricctl.sim.batch.compiled.build import build as build_kinds

    for kind, state in build_kinds(_kinds(kinds, all_)).items():
        typer.echo(f"{kind}: {'already compiled' if state == 'cached' else 'compiled'}")


@cache_app.command("clear")
def clear(old: bool = typer.Option(False, "--old", help="only the folders of other fricctl/numba versions")) -> None:
    """Remove compiled kernels (the next run compiles again)."""
    from fricctl.sim.batch.compiled.build import folder
    from fricctl.sim.batch.compiled.cache import cache_root

    root = cache_root()
    targets = [p for p in (root / "numba").glob("*") if p.is_dir() and (not old or p != folder())] \
        if (root / "numba").is_dir() else []
    if not old and (root / "kernels").is_dir():
        targets.append(root / "kernels")
    for p in targets:
        shutil.rmtree(p, ignore_errors=True)
    typer.echo(f"removed {len(targets)} folder(s) under {root}")
