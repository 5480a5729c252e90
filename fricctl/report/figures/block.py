"""Block-plant runs (the stick-slip benchmarks): position, velocity and friction force against time,
and the friction–velocity loop F(v), whose hysteresis is LuGre's signature (docs/physics.md § Friction)."""

from __future__ import annotations

from pathlib import Path

from fricctl.report.collect import legend_labels
from fricctl.report.figures.base import FigureOut, new_figure, safe_name, save, thin

__all__ = ["plot_block", "is_block_run"]


def is_block_run(run) -> bool:
    """A run of the 1-DOF block (state ``x`` and ``v``, no pole)."""
    return run.t.size > 1 and run.state("x") is not None and run.state("v") is not None


def plot_block(group: str, runs, fig_dir: Path) -> FigureOut | None:
    """x(t), v(t), F(t) and F against v of the block runs of a group, overlaid."""
    runs = [r for r in runs if is_block_run(r)]
    if not runs:
        return None
    fig, ax = new_figure(2, 2, size=(10.0, 6.0))
    (ax_x, ax_loop), (ax_v, ax_f) = ax
    labels = legend_labels(runs)
    for j, (r, lab) in enumerate(zip(runs, labels)):
        kw = dict(lw=1.1, color=f"C{j}", label=lab)
        ax_x.plot(*thin(r.t, r.state("x")), **kw)
        ax_v.plot(*thin(r.t, r.state("v")), **kw)
        if r.friction.size == r.t.size:
            ax_f.plot(*thin(r.t, r.friction), **kw)
            v, F = thin(r.state("v"), r.friction)
            ax_loop.plot(v, F, lw=0.9, color=f"C{j}", label=lab)
    ax_x.set_ylabel("block position x [m]")
    ax_v.set_ylabel("block velocity v [m/s]")
    ax_f.set_ylabel("friction force F [N]")
    for a in (ax_x, ax_v, ax_f):
        a.set_xlabel("time t [s]")
    ax_loop.set_xlabel("block velocity v [m/s]")
    ax_loop.set_ylabel("friction force F [N]")
    ax_loop.set_title("friction against velocity (hysteresis loop)", fontsize=9)
    ax_x.set_title("position, velocity and friction force against time", fontsize=9)
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
        a.axhline(0.0, color="k", lw=0.5)
    ax_x.legend(fontsize=7, loc="best")
    names = ", ".join(r.name for r in runs)
    cap = (f"Block runs {names}: position x(t), velocity v(t) and friction force F(t) (left, bottom right), "
           "and F against v (top right): stick phases sit at v = 0, a loop that opens shows the friction's "
           "memory (LuGre bristles).")
    return save(fig, fig_dir, f"{safe_name(group)}_block", cap)

