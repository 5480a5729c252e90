"""Long labels in figures (compensator stacks, rig settings): wrapped, and legends below the panels,
so that no text runs off the figure."""

from __future__ import annotations

import textwrap

__all__ = ["wrap", "legend_below"]


def wrap(text: str, width: int = 50) -> str:
    """``text`` on lines of at most ``width`` characters, broken after a space or a comma (a longer word stays whole)."""
    return "\n".join(textwrap.wrap(str(text), width=width, break_long_words=False, break_on_hyphens=False)) or str(text)


def legend_below(fig, handles, labels, width: int = 55, fontsize: float = 7):
    """One legend for the whole figure, under its panels (constrained layout keeps it inside the figure),
    labels wrapped to ``width`` characters, in as many columns as the figure's width holds."""
    if not handles:
        return None
    w_in = fig.get_size_inches()[0]
    longest = max(min(len(str(lab)), width) for lab in labels)
    # a column takes about 0.55 em per character at this font size plus the marker
    col_in = (longest * 0.55 + 4) * fontsize / 72
    ncols = max(1, min(len(labels), int(w_in // col_in)))
    return fig.legend(handles, [wrap(lab, width) for lab in labels], loc="outside lower center", ncols=ncols,
                      fontsize=fontsize, frameon=False)
